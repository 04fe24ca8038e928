// The C# binding's test, run with mono against the built plugin:
//   mono BindingTest.exe REFERENCE_ESTIMATES LAYOUT_FILE FRAMES
// 1. every binding struct has the header's size and field offsets (LAYOUT_FILE from struct_layout);
// 2. negotiation through the binding, and its refusals;
// 3. the two-person scene of samples/plugin_host/scene.h, reproduced here bit for bit, tracked
//    through the binding: the final estimates match the C host's (REFERENCE_ESTIMATES) to 1e-12,
//    and the per-frame loop allocates no managed memory;
// 4. failures become ComocapException with the tracker's message and change nothing;
//    disposed handles are refused;
// 5. the same scene fed from a producer thread through an Inbox gives the same estimates.
using System;
using System.Collections.Generic;
using System.Globalization;
using System.IO;
using System.Runtime.InteropServices;
using System.Threading;
using Comocap;

static class Scene
{
    public const int Users = 2, PerUser = 13, Anchors = 4, Body = Users * PerUser;
    public const int RangesPerFrame = Body * Anchors + Body * (Body - 1) / 2;
    public const double Rate = 120.0, Sigma = 0.002, Pi = 3.14159265358979323846;
    public const ulong Seed = 7;
    public static readonly double[] AnchorXyz = { -3, 0.2, -3, 3, 2.5, -3, 3, 0.2, 3, -3, 2.5, 3 };

    public static uint BodyId(int user, int k) { return (uint)((user + 1) * 100 + k); }
    public static uint AnchorId(int e) { return (uint)(1000 + e); }
    public static double FrameTime(int frame) { return frame / Rate; }

    static ulong NextU64(ref ulong s)
    {
        ulong z = (s += 0x9E3779B97F4A7C15UL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9UL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBUL;
        return z ^ (z >> 31);
    }

    static double Noise(ref ulong s, double sigma)
    {
        double sum = 0.0;
        for (int i = 0; i < 12; ++i) sum += (double)(NextU64(ref s) >> 11) * (1.0 / 9007199254740992.0);
        return sigma * (sum - 6.0);
    }

    // truth: [Users * PerUser * 3], user-major.
    public static void BodyPoints(int user, double t, double[] truth)
    {
        double dir = user == 0 ? 1.0 : -1.0;
        double z0 = -1.0 * dir, speed = 0.35 * dir;
        double cz = z0 + speed * (t < 2.0 ? t : 2.0);
        for (int k = 0; k < PerUser; ++k)
        {
            double a = 2.0 * Pi * k / PerUser;
            int o = (user * PerUser + k) * 3;
            truth[o + 0] = 0.2 * Math.Cos(a) + (user == 0 ? 0.0 : 0.05);
            truth[o + 1] = 0.1 + 1.6 * k / (PerUser - 1);
            truth[o + 2] = cz + 0.12 * Math.Sin(a) + 0.05 * Math.Sin(3.0 * t + k);
        }
    }

    static double Distance(double[] a, int ao, double[] b, int bo)
    {
        double dx = a[ao] - b[bo], dy = a[ao + 1] - b[bo + 1], dz = a[ao + 2] - b[bo + 2];
        return Math.Sqrt(dx * dx + dy * dy + dz * dz);
    }

    public static void Frame(int frame, ref ulong rng, double[] truth, RangeMeasurement[] output)
    {
        double t = FrameTime(frame);
        int n = 0;
        for (int u = 0; u < Users; ++u) BodyPoints(u, t, truth);
        for (int u = 0; u < Users; ++u)
            for (int k = 0; k < PerUser; ++k)
            {
                int ko = (u * PerUser + k) * 3;
                for (int e = 0; e < Anchors; ++e)
                {
                    double range = Distance(truth, ko, AnchorXyz, 3 * e) + Noise(ref rng, Sigma);
                    output[n++] = new RangeMeasurement(t, BodyId(u, k), AnchorId(e), range, Sigma);
                }
                for (int v = u; v < Users; ++v)
                    for (int j = (v == u ? k + 1 : 0); j < PerUser; ++j)
                    {
                        double range = Distance(truth, ko, truth, (v * PerUser + j) * 3) + Noise(ref rng, Sigma);
                        output[n++] = new RangeMeasurement(t, BodyId(u, k), BodyId(v, j), range, Sigma);
                    }
            }
    }

    public static Tracker MakeTracker()
    {
        using (Rig rig = new Rig())
        {
            for (int u = 0; u < Users; ++u)
            {
                rig.AddUser((uint)(u + 1), u == 0 ? "walker +z" : "walker -z");
                for (int k = 0; k < PerUser; ++k) rig.AddBodyTransceiver(BodyId(u, k), (uint)(u + 1), null);
            }
            for (int e = 0; e < Anchors; ++e)
                rig.AddAnchor(AnchorId(e), new Double3(AnchorXyz[3 * e], AnchorXyz[3 * e + 1], AnchorXyz[3 * e + 2]), 0.0, "anchor");
            return new Tracker(rig); // the tracker copies the rig, which is disposed here
        }
    }
}

static class BindingTest
{
    static int failures;

    static void Expect(bool condition, string what)
    {
        if (condition) return;
        Console.Error.WriteLine("FAILED: " + what);
        ++failures;
    }

    static void CheckLayout(string path)
    {
        int checkedCount = 0;
        foreach (string line in File.ReadAllLines(path))
        {
            string[] parts = line.Split(' ');
            int expected = int.Parse(parts[1], CultureInfo.InvariantCulture);
            string[] name = parts[0].Split('.');
            Type type = typeof(Tracker).Assembly.GetType("Comocap." + name[0]);
            if (type == null) { Expect(false, "the binding has no struct " + name[0]); continue; }
            int actual = name.Length == 1 ? Marshal.SizeOf(type) : (int)Marshal.OffsetOf(type, name[1]);
            Expect(actual == expected, parts[0] + ": C says " + expected + ", C# says " + actual);
            ++checkedCount;
        }
        Expect(checkedCount > 40, "the layout file has the expected entries");
        Console.WriteLine("layout: " + checkedCount + " sizes and offsets match the C headers");
    }

    static void CheckNegotiation()
    {
        Plugin.Load();
        Expect(Plugin.NegotiatedVersion == Plugin.ApiVersion, "negotiated the binding's version");
        Expect(Plugin.VersionMajor(Plugin.NegotiatedVersion) == 2, "table major 2");
        Expect(Plugin.HasSimulator, "the table has the simulator");
        uint newest = Plugin.Negotiate(Plugin.MakeVersion(2, 7, 0));
        Expect(Plugin.VersionMajor(newest) == 2 && Plugin.VersionMinor(newest) <= 7,
               "a newer minor is answered with the plugin's newest minor");
        try
        {
            Plugin.Negotiate(Plugin.MakeVersion(1, 4, 0));
            Expect(false, "major 1 must be refused");
        }
        catch (ComocapException e)
        {
            Expect(e.Code == Result.ErrorVersionUnsupported, "major 1 refused with VersionUnsupported, got " + e.Code);
        }
        Console.WriteLine("plugin: comocap " + Plugin.LibraryVersionString + ", table " +
                          Plugin.VersionMajor(Plugin.NegotiatedVersion) + "." + Plugin.VersionMinor(Plugin.NegotiatedVersion) +
                          " (" + Plugin.TableSize + " bytes)");
    }

    // id -> 16 numbers (initialised, p, v, P) from the C host's file.
    static Dictionary<uint, double[]> ReadReference(string path)
    {
        var result = new Dictionary<uint, double[]>();
        foreach (string line in File.ReadAllLines(path))
        {
            if (line.StartsWith("#")) continue;
            string[] f = line.Split(' ');
            double[] values = new double[16];
            for (int i = 0; i < 16; ++i) values[i] = double.Parse(f[i + 1], NumberStyles.Float, CultureInfo.InvariantCulture);
            result[uint.Parse(f[0], CultureInfo.InvariantCulture)] = values;
        }
        return result;
    }

    static double CompareWithReference(Tracker tracker, Dictionary<uint, double[]> reference, string what)
    {
        TransceiverState[] states = new TransceiverState[256];
        for (int i = 0; i < states.Length; ++i) states[i] = TransceiverState.Init();
        int count = tracker.GetStates(states);
        Expect(count == reference.Count, what + ": " + count + " states, the C host wrote " + reference.Count);
        double worst = 0.0;
        for (int i = 0; i < count; ++i)
        {
            double[] r;
            if (!reference.TryGetValue(states[i].TransceiverId, out r)) { Expect(false, what + ": id " + states[i].TransceiverId + " not in the reference"); continue; }
            double[] mine = new double[16];
            mine[0] = states[i].Initialised;
            for (int a = 0; a < 3; ++a) { mine[1 + a] = states[i].Position[a]; mine[4 + a] = states[i].Velocity[a]; }
            for (int a = 0; a < 9; ++a) mine[7 + a] = states[i].PositionCovariance[a];
            for (int k = 0; k < 16; ++k) worst = Math.Max(worst, Math.Abs(mine[k] - r[k]));
        }
        Expect(worst <= 1e-12, what + ": largest difference from the C host " + worst.ToString("R", CultureInfo.InvariantCulture) + " > 1e-12");
        Console.WriteLine(what + ": " + count + " final estimates, largest difference from the C host " +
                          worst.ToString("R", CultureInfo.InvariantCulture));
        return worst;
    }

    static void TrackDirect(int frames, Dictionary<uint, double[]> reference)
    {
        RangeMeasurement[] batch = new RangeMeasurement[Scene.RangesPerFrame];
        double[] truth = new double[Scene.Body * 3];
        TransceiverState state = TransceiverState.Init();
        RelativePosition relative = RelativePosition.Init();
        TransceiverState ahead = TransceiverState.Init();
        StepDiagnostics diagnostics = StepDiagnostics.Init();
        ulong rng = Scene.Seed;
        double sumSq = 0.0;
        long samples = 0, allocated = 0;
        using (Tracker tracker = Scene.MakeTracker())
        {
            const int warmUp = 5; // the runtime's first calls through each delegate compile stubs
            for (int f = 1; f <= frames; ++f)
            {
                long before = f > warmUp ? GC.GetAllocatedBytesForCurrentThread() : 0;
                Scene.Frame(f, ref rng, truth, batch);
                tracker.PushRanges(batch, batch.Length);
                tracker.Advance(Scene.FrameTime(f));
                tracker.GetDiagnostics(ref diagnostics);
                for (int i = 0; i < Scene.Body; ++i)
                {
                    if (!tracker.TryGetState(Scene.BodyId(i / Scene.PerUser, i % Scene.PerUser), ref state)) continue;
                    if (Scene.FrameTime(f) < 0.5) continue;
                    for (int a = 0; a < 3; ++a) sumSq += (state.Position[a] - truth[3 * i + a]) * (state.Position[a] - truth[3 * i + a]);
                    ++samples;
                }
                tracker.TryGetRelative(Scene.BodyId(0, 12), Scene.BodyId(1, 12), ref relative);
                // The engine's display time, 15 ms ahead: a prediction, in the allocation-free loop.
                Result located = tracker.Locate(Scene.BodyId(0, 12), tracker.Time + 0.015, ref ahead);
                if (located != Result.Success && located != Result.NotReady) Expect(false, "direct: locate answered " + located);
                if (f > warmUp) allocated += GC.GetAllocatedBytesForCurrentThread() - before;
            }
            double rmsMm = 1000.0 * Math.Sqrt(sumSq / Math.Max(samples, 1));
            Console.WriteLine("direct: " + frames + " frames, rms_mm " + rmsMm.ToString("F3", CultureInfo.InvariantCulture) +
                              ", " + diagnostics.TotalUsed + " ranges used, managed bytes allocated per frame after warm-up: " +
                              (allocated / (double)(frames - warmUp)).ToString("F1", CultureInfo.InvariantCulture));
            Expect(samples > 0 && rmsMm < 5.0, "direct: the scene is tracked (rms_mm " + rmsMm + ")");
            Expect(allocated == 0, "direct: the per-frame loop allocated " + allocated + " managed bytes");
            // At the tracker's own time, locate is the state itself.
            TransceiverState now = TransceiverState.Init(), at = TransceiverState.Init();
            Expect(tracker.TryGetState(Scene.BodyId(0, 12), ref now), "direct: a state to locate");
            Expect(tracker.Locate(Scene.BodyId(0, 12), tracker.Time, ref at) == Result.Success, "direct: locate now");
            Expect(at.Position[0] == now.Position[0] && at.Position[1] == now.Position[1] && at.Position[2] == now.Position[2],
                   "direct: locate at the tracker's time equals the state");
            Expect(tracker.Locate(Scene.BodyId(0, 12), tracker.Time + 0.5, ref at) == Result.Extrapolated,
                   "direct: 0.5 s ahead is extrapolated");
            CompareWithReference(tracker, reference, "direct");
            CheckFailures(tracker, batch);
        }
    }

    static void CheckFailures(Tracker tracker, RangeMeasurement[] batch)
    {
        TransceiverState before = TransceiverState.Init(), after = TransceiverState.Init();
        tracker.TryGetState(Scene.BodyId(0, 0), ref before);
        double time = tracker.Time;
        RangeMeasurement[] bad = new RangeMeasurement[2];
        bad[0] = batch[0];
        bad[1] = batch[1];
        bad[1].ToId = 999;
        try
        {
            tracker.PushRanges(bad, 2);
            Expect(false, "an unknown id must throw");
        }
        catch (ComocapException e)
        {
            Expect(e.Code == Result.ErrorUnknownId, "unknown id gives ErrorUnknownId, got " + e.Code);
            Expect(e.Message.Contains("999") && e.Message.Contains("COMOCAP_ERROR_UNKNOWN_ID"), "the message names the code and the id: " + e.Message);
        }
        try
        {
            tracker.Advance(time - 1.0);
            Expect(false, "advancing backwards must throw");
        }
        catch (ComocapException e)
        {
            Expect(e.Code == Result.ErrorTimeBackwards, "backwards advance gives ErrorTimeBackwards, got " + e.Code);
        }
        tracker.TryGetState(Scene.BodyId(0, 0), ref after);
        Expect(tracker.Time == time && after.Position.X == before.Position.X && after.Position.Z == before.Position.Z,
               "failed calls change nothing");
        try
        {
            Plugin.ParseMethod("kalman");
            Expect(false, "an unknown method name must throw");
        }
        catch (ComocapException e)
        {
            Expect(e.Code == Result.ErrorInvalidArgument, "unknown method gives ErrorInvalidArgument");
        }
        Expect(Plugin.ParseMethod("ms-comocap") == Method.MsComocap && Plugin.MethodName(Method.EnvOnly) == "env-only", "method names");
        using (Rig rig = new Rig())
        {
            rig.AddUser(1, "a");
            try
            {
                rig.AddUser(1, "b");
                Expect(false, "a duplicate user must throw");
            }
            catch (ComocapException e)
            {
                Expect(e.Code == Result.ErrorDuplicateId, "duplicate user gives ErrorDuplicateId, got " + e.Code);
            }
            try
            {
                new Tracker(rig).Dispose();
                Expect(false, "a rig without anchors must be refused");
            }
            catch (ComocapException e)
            {
                Expect(e.Code == Result.ErrorNoEnvironment, "no anchors gives ErrorNoEnvironment, got " + e.Code);
            }
        }
        Tracker gone = Scene.MakeTracker();
        gone.Dispose();
        try
        {
            gone.Advance(1.0);
            Expect(false, "a disposed tracker must be refused");
        }
        catch (ObjectDisposedException)
        {
        }
        Console.WriteLine("failures: exceptions carry the code and the tracker's message; nothing changed");
    }

    // A producer thread pushes every frame (retrying when full); the main thread polls.
    static void TrackThroughInbox(int frames, Dictionary<uint, double[]> reference)
    {
        using (Tracker tracker = Scene.MakeTracker())
        using (Inbox inbox = new Inbox(tracker, 3 * Scene.RangesPerFrame))
        {
            int published = 0;
            long retries = 0;
            Exception producerError = null;
            Thread producer = new Thread(() =>
            {
                try
                {
                    RangeMeasurement[] batch = new RangeMeasurement[Scene.RangesPerFrame];
                    double[] truth = new double[Scene.Body * 3];
                    ulong rng = Scene.Seed;
                    for (int f = 1; f <= frames; ++f)
                    {
                        Scene.Frame(f, ref rng, truth, batch);
                        while (!inbox.TryPush(batch, batch.Length)) { Interlocked.Increment(ref retries); Thread.Sleep(0); }
                        Volatile.Write(ref published, f);
                    }
                }
                catch (Exception e) { producerError = e; Volatile.Write(ref published, frames); }
            });
            producer.Start();
            int advanced = 0, polls = 0;
            while (advanced < frames)
            {
                int ready = Volatile.Read(ref published); // read before draining: those frames are all queued
                int refused;
                inbox.Drain(out refused);
                Expect(refused == 0, "inbox: the tracker refused " + refused + ": " + inbox.LastError);
                for (int f = advanced + 1; f <= ready; ++f) tracker.Advance(Scene.FrameTime(f));
                advanced = Math.Max(advanced, ready);
                ++polls;
                if (advanced < frames) Thread.Sleep(1);
            }
            producer.Join();
            Expect(producerError == null, "inbox: producer thread failed: " + producerError);
            InboxStats stats = InboxStats.Init();
            inbox.GetStats(ref stats);
            Expect(stats.Delivered == (ulong)(frames * Scene.RangesPerFrame) && stats.Refused == 0, "inbox: every range delivered");
            Expect(stats.Dropped == (ulong)(retries * Scene.RangesPerFrame), "inbox: dropped counts the refused pushes");
            Console.WriteLine("inbox: " + polls + " polls, " + stats.Delivered + " delivered, high water " + stats.HighWater +
                              " of " + stats.Capacity + ", " + retries + " full-inbox retries");
            CompareWithReference(tracker, reference, "inbox");
        }
    }


    // The CMU handshake through the simulator of table 1.1, as plugin_host --scene handshake does
    // (room4, the comocap method, default simulator options): same cycles, same final estimates.
    const uint RightWristA = 108, RightWristB = 208; // comocap_sim.h ids: (u + 1) * 100 + k, k = 8

    static void TrackHandshake(string bvhA, string bvhB, int frames, Dictionary<uint, double[]> reference)
    {
        using (Scenario scenario = Scenario.CreateBvh(bvhA, bvhB, SimConfig.Defaults(), "room4", null))
        {
            SimInfo info = scenario.Info;
            Expect(info.Users == 2 && info.BodyTransceivers == 26 && info.EnvironmentTransceivers == 4,
                   "handshake: 2 users, 26 body and 4 environment transceivers");
            Tracker tracker;
            using (Rig rig = scenario.CreateRig()) tracker = new Tracker(rig);
            using (tracker)
            {
                if (frames > (int)info.Cycles) frames = (int)info.Cycles;
                // Sized once from the first cycle's counts; the loop then reuses them.
                RangeMeasurement[] ranges = new RangeMeasurement[0];
                PositionFix[] fixes = new PositionFix[0];
                SimTruth[] truth = new SimTruth[info.BodyTransceivers];
                for (int i = 0; i < truth.Length; ++i) truth[i] = SimTruth.Init();
                TransceiverState state = TransceiverState.Init();
                RelativePosition relative = RelativePosition.Init();
                double sumSq = 0.0, relSumSq = 0.0;
                long samples = 0, relSamples = 0, allocated = 0, measuredCycles = 0;
                // Warm-up: the first 5 cycles, and the first 5 after settling, whose first calls
                // (a delegate's stub, the first use of an indexer) are compiled by the runtime.
                const int warmUp = 5;
                int settledAt = int.MaxValue;
                for (int f = 1; f <= frames; ++f)
                {
                    long before = GC.GetAllocatedBytesForCurrentThread();
                    double t;
                    if (!scenario.Step(out t)) { Expect(false, "handshake: the scenario ended before cycle " + f); break; }
                    int n = scenario.RangeCount();
                    if (n > ranges.Length) ranges = Grow(ranges, n, new RangeMeasurement(0, 0, 0, 0, 0));
                    n = scenario.GetRanges(ranges);
                    tracker.PushRanges(ranges, n);
                    PositionFix fixInit = new PositionFix(); fixInit.Type = StructureType.PositionFix;
                    int nf = scenario.GetFixes(fixes);
                    if (nf > fixes.Length) { fixes = Grow(fixes, nf, fixInit); nf = scenario.GetFixes(fixes); }
                    for (int i = 0; i < nf; ++i) tracker.PushFix(ref fixes[i]);
                    tracker.Advance(t);
                    int nt = scenario.GetTruth(truth);
                    // Every call is made every cycle (the first call through a delegate compiles
                    // a stub, which the warm-up absorbs); errors count after 0.5 s of settling.
                    bool settled = t >= 0.5;
                    if (settled && settledAt == int.MaxValue) settledAt = f;
                    int wristA = -1, wristB = -1;
                    for (int i = 0; i < nt; ++i)
                    {
                        if (truth[i].TransceiverId == RightWristA) wristA = i;
                        if (truth[i].TransceiverId == RightWristB) wristB = i;
                        if (!tracker.TryGetState(truth[i].TransceiverId, ref state) || !settled) continue;
                        for (int a = 0; a < 3; ++a)
                            sumSq += (state.Position[a] - truth[i].Position[a]) * (state.Position[a] - truth[i].Position[a]);
                        ++samples;
                    }
                    if (tracker.TryGetRelative(RightWristA, RightWristB, ref relative) && settled && wristA >= 0 && wristB >= 0)
                    {
                        for (int a = 0; a < 3; ++a)
                        {
                            double d = relative.Offset[a] - (truth[wristB].Position[a] - truth[wristA].Position[a]);
                            relSumSq += d * d;
                        }
                        ++relSamples;
                    }
                    if (f > warmUp && (f < settledAt || f > settledAt + warmUp)) { allocated += GC.GetAllocatedBytesForCurrentThread() - before; ++measuredCycles; }
                }
                double rmsMm = 1000.0 * Math.Sqrt(sumSq / Math.Max(samples, 1));
                double relMm = 1000.0 * Math.Sqrt(relSumSq / Math.Max(relSamples, 1));
                Console.WriteLine("handshake: " + frames + " cycles, rms_mm " + rmsMm.ToString("F3", CultureInfo.InvariantCulture) +
                                  ", rel_wrist_rms_mm " + relMm.ToString("F3", CultureInfo.InvariantCulture) +
                                  ", managed bytes allocated per cycle after warm-up: " +
                                  (allocated / (double)Math.Max(measuredCycles, 1)).ToString("F1", CultureInfo.InvariantCulture) +
                                  " (" + measuredCycles + " cycles measured)");
                Expect(samples > 0 && relSamples > 0, "handshake: estimates after 0.5 s");
                Expect(allocated == 0, "handshake: the per-cycle loop allocated " + allocated + " managed bytes");
                CompareWithReference(tracker, reference, "handshake");
                CheckScenarioFailures(scenario, bvhA, bvhB);
            }
        }
    }

    static T[] Grow<T>(T[] old, int n, T init)
    {
        T[] grown = new T[n];
        for (int i = 0; i < n; ++i) grown[i] = init;
        return grown;
    }

    static void CheckScenarioFailures(Scenario scenario, string bvhA, string bvhB)
    {
        try
        {
            scenario.GetRanges(new RangeMeasurement[1]); // too small, and the tag is not set
            Expect(false, "handshake: a one-element range array must be refused");
        }
        catch (ComocapException e)
        {
            Expect(e.Code == Result.ErrorSizeInsufficient, "handshake: short array refused with SizeInsufficient, got " + e.Code);
        }
        try
        {
            using (Scenario.CreateBvh(bvhB + ".missing", bvhB, SimConfig.Defaults(), null, null)) { }
            Expect(false, "handshake: a missing BVH must be refused");
        }
        catch (ComocapException e)
        {
            Expect(e.Code == Result.ErrorFileIo && e.Message.Contains(".missing"),
                   "handshake: a missing BVH is refused with FileIo and its name, got " + e.Message);
        }
        Scenario gone = Scenario.CreateBvh(bvhA, bvhB, SimConfig.Defaults(), null, null);
        gone.Dispose();
        try
        {
            double t;
            gone.Step(out t);
            Expect(false, "handshake: a disposed scenario must be refused");
        }
        catch (ObjectDisposedException)
        {
        }
        Console.WriteLine("handshake: failures carry the code and the scenario's message; disposed scenarios refused");
    }

    static int Main(string[] args)
    {
        if (args.Length == 5 && args[0] == "--handshake")
        {
            try
            {
                Plugin.Load();
                Expect(Plugin.HasSimulator, "the plugin has the simulator");
                TrackHandshake(args[2], args[3], int.Parse(args[4], CultureInfo.InvariantCulture), ReadReference(args[1]));
            }
            catch (Exception e)
            {
                Console.Error.WriteLine("FAILED with an exception: " + e);
                return 1;
            }
            if (failures > 0) Console.Error.WriteLine(failures + " checks failed");
            return failures == 0 ? 0 : 1;
        }
        if (args.Length != 3)
        {
            Console.Error.WriteLine("usage: mono BindingTest.exe REFERENCE_ESTIMATES LAYOUT_FILE FRAMES\n" +
                                    "       mono BindingTest.exe --handshake REFERENCE_ESTIMATES BVH_A BVH_B FRAMES");
            return 2;
        }
        try
        {
            CheckLayout(args[1]);
            CheckNegotiation();
            Dictionary<uint, double[]> reference = ReadReference(args[0]);
            int frames = int.Parse(args[2], CultureInfo.InvariantCulture);
            TrackDirect(frames, reference);
            TrackThroughInbox(frames, reference);
        }
        catch (Exception e)
        {
            Console.Error.WriteLine("FAILED with an exception: " + e);
            return 1;
        }
        if (failures > 0) Console.Error.WriteLine(failures + " checks failed");
        return failures == 0 ? 0 : 1;
    }
}
