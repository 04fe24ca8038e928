// Comocap.cs - the C# binding of the comocap engine plugin (libcomocap_plugin.so / comocap_plugin.dll),
// for Unity-style engines and any Mono/.NET host. One file, no dependencies, no unsafe code.
//
// How it reaches the native code: the plugin exports one function, comocap_plugin_get_api; Plugin.Load
// calls it through [DllImport("comocap_plugin")], negotiates the table version, and turns each
// function pointer of the table into a delegate once. Every later call goes through those delegates.
//
// Rules, as in comocap_plugin.h:
//  - Create the Rig, Tracker and Inbox on one thread (the engine's main thread) and make every
//    Tracker call there. Inbox.Push may be called from any thread (a network thread), concurrently
//    with the main thread's Inbox.Drain and Tracker calls.
//  - Handles are SafeHandles: Dispose() frees them at once; a forgotten one is freed by the
//    finalizer. An Inbox keeps its Tracker's native handle alive until the Inbox is released.
//  - Failed calls throw ComocapException carrying the result code and the object's last-error
//    message. The only expected, non-exceptional outcomes come back as bool: an estimate not ready
//    yet (TryGetState, TryGetRelative) and a full inbox (Inbox.TryPush).
//  - Per-frame calls do not allocate: arrays and structs are caller-owned and blittable, so the
//    runtime pins them for the call instead of copying; pass a reused array with a count.
using System;
using System.Runtime.InteropServices;
using Microsoft.Win32.SafeHandles;

namespace Comocap
{
    // The enums (Result, StructureType, Method, ...) and the structs' fields are generated from the
    // headers into ComocapNative.g.cs (scripts/api_registry.py); this file adds their helpers.

    /// <summary>A failed call: its result code and the native object's last-error message.</summary>
    public sealed class ComocapException : Exception
    {
        public Result Code { get; private set; }
        public ComocapException(Result code, string message)
            : base(Plugin.ResultName(code) + (string.IsNullOrEmpty(message) ? "" : ": " + message))
        {
            Code = code;
        }
    }

    // ---- the structs of comocap.h and comocap_plugin.h, field for field ----------------------

    [StructLayout(LayoutKind.Sequential)]
    public struct Double3
    {
        public double X, Y, Z;
        public Double3(double x, double y, double z) { X = x; Y = y; Z = z; }
        public double this[int i] { get { return i == 0 ? X : i == 1 ? Y : Z; } }
    }

    /// <summary>A row-major 3x3 matrix (double[9] in C).</summary>
    [StructLayout(LayoutKind.Sequential)]
    public struct Double3x3
    {
        public double M00, M01, M02, M10, M11, M12, M20, M21, M22;
        public double this[int i]
        {
            get
            {
                switch (i)
                {
                    case 0: return M00; case 1: return M01; case 2: return M02;
                    case 3: return M10; case 4: return M11; case 5: return M12;
                    case 6: return M20; case 7: return M21; default: return M22;
                }
            }
        }
    }

    public partial struct TrackerConfig
    {
        /// <summary>COMOCAP_TRACKER_CONFIG_INIT.</summary>
        public static TrackerConfig Defaults()
        {
            TrackerConfig c = new TrackerConfig();
            c.Type = StructureType.TrackerConfig;
            c.Method = Method.Comocap;
            c.ProcessNoiseQ = 10.0; c.DefaultRangeSigma = 0.002; c.GateChi2 = 16.0;
            c.SelectionFraction = 2.0 / 3.0; c.MaxRange = 100.0; c.TimeTolerance = 0.05;
            c.GroupWindow = 0.0; c.MaxPending = 65536u;
            c.InitialPositionSigma = 0.05; c.InitialVelocitySigma = 0.5;
            c.Structure = Structure.Decoupled; c.Threads = 0u; c.MaxReferenceUsers = 3u;
            return c;
        }
    }

    public partial struct RangeMeasurement
    {
        public RangeMeasurement(double time, uint fromId, uint toId, double range, double sigma)
        {
            Type = StructureType.RangeMeasurement; Next = IntPtr.Zero;
            Time = time; FromId = fromId; ToId = toId; Range = range; Sigma = sigma; Flags = 0;
        }
    }

    public partial struct TransceiverState
    {
        public static TransceiverState Init() { TransceiverState s = new TransceiverState(); s.Type = StructureType.TransceiverState; return s; }
    }

    public partial struct RelativePosition
    {
        public static RelativePosition Init() { RelativePosition r = new RelativePosition(); r.Type = StructureType.RelativePosition; return r; }
    }

    public partial struct StepDiagnostics
    {
        public static StepDiagnostics Init() { StepDiagnostics d = new StepDiagnostics(); d.Type = StructureType.StepDiagnostics; return d; }
    }

    public partial struct UserStatus
    {
        public static UserStatus Init() { UserStatus s = new UserStatus(); s.Type = StructureType.UserStatus; return s; }
    }

    public partial struct InboxConfig
    {
        public static InboxConfig Defaults() { InboxConfig c = new InboxConfig(); c.Type = StructureType.PluginInboxConfig; c.Capacity = 8192u; return c; }
    }

    public partial struct InboxStats
    {
        public static InboxStats Init() { InboxStats s = new InboxStats(); s.Type = StructureType.PluginInboxStats; return s; }
    }

    // ---- the structs of comocap_sim.h ---------------------------------------------------------

    public partial struct SimConfig
    {
        /// <summary>COMOCAP_SIM_CONFIG_INIT.</summary>
        public static SimConfig Defaults()
        {
            SimConfig o = new SimConfig();
            o.Type = StructureType.SimConfig;
            o.RateHz = 120.0; o.NoiseSigma = 0.002; o.Seed = 1u; o.ContactDistance = 0.12;
            o.Timing = SimTiming.AllPairs; o.SpeedOfSound = 343.0; o.NlosProbability = 0.0;
            o.NlosMeanExcess = 0.1; o.DropoutProbability = 0.0;
            return o;
        }
    }

    public partial struct SimInfo
    {
        public static SimInfo Init() { SimInfo i = new SimInfo(); i.Type = StructureType.SimInfo; return i; }
    }

    public partial struct SimTruth
    {
        public static SimTruth Init() { SimTruth t = new SimTruth(); t.Type = StructureType.SimTruth; return t; }
    }

    // ---- the table --------------------------------------------------------------------------

    internal static class Fn
    {
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate uint GetVersion();
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr GetString();
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr ResultToString(Result r);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result RigCreate(out IntPtr rig);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate void Destroy(IntPtr handle);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result RigAddUser(RigHandle rig, ref UserInfo info);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result RigAddTransceiver(RigHandle rig, ref TransceiverInfo info);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result RigLoadJson(RigHandle rig, [MarshalAs(UnmanagedType.LPStr)] string path);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result RigGetCounts(RigHandle rig, out uint users, out uint body, out uint environment);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr RigLastError(RigHandle rig);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr MethodName(Method m);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result MethodFromName([MarshalAs(UnmanagedType.LPStr)] string name, out Method m);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerCreate(RigHandle rig, ref TrackerConfig config, out IntPtr tracker);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr TrackerLastError(TrackerHandle tracker);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerPushRanges(TrackerHandle tracker, [In] RangeMeasurement[] ranges, uint count);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerPushFix(TrackerHandle tracker, ref PositionFix fix);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerSetInitialState(TrackerHandle tracker, uint id, ref Double3 position, ref Double3 velocity, double positionSigma, double velocitySigma);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerAdvance(TrackerHandle tracker, double t);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate double TrackerTime(TrackerHandle tracker);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerGetState(TrackerHandle tracker, uint id, ref TransceiverState state);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerGetStates(TrackerHandle tracker, uint capacity, out uint count, [In, Out] TransceiverState[] states);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerGetRelative(TrackerHandle tracker, uint a, uint b, ref RelativePosition relative);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerLocate(TrackerHandle tracker, uint id, double time, ref TransceiverState state);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerLocateRelative(TrackerHandle tracker, uint a, uint b, double time, ref RelativePosition relative);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerGetDiagnostics(TrackerHandle tracker, ref StepDiagnostics diagnostics);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result TrackerGetUserStatus(TrackerHandle tracker, uint user, ref UserStatus status);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result InboxCreate(TrackerHandle tracker, ref InboxConfig config, out IntPtr inbox);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result InboxPushRanges(InboxHandle inbox, [In] RangeMeasurement[] ranges, uint count);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result InboxDrain(InboxHandle inbox, out uint delivered, out uint refused);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result InboxGetStats(InboxHandle inbox, ref InboxStats stats);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr InboxLastError(InboxHandle inbox);
        // 1.1: comocap_sim.h
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimCreateBvh([MarshalAs(UnmanagedType.LPStr)] string bvhA, [MarshalAs(UnmanagedType.LPStr)] string bvhB, ref SimConfig options, out IntPtr scenario);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimCreateCsv([MarshalAs(UnmanagedType.LPStr)] string csvPath, ref SimConfig options, out IntPtr scenario);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr SimLastError(SimScenarioHandle scenario);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimGetInfo(SimScenarioHandle scenario, ref SimInfo info);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimCreateRig(SimScenarioHandle scenario, out IntPtr rig);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimStep(SimScenarioHandle scenario, out double time);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimReset(SimScenarioHandle scenario);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimGetRanges(SimScenarioHandle scenario, uint capacity, out uint count, [In, Out] RangeMeasurement[] ranges);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimGetFixes(SimScenarioHandle scenario, uint capacity, out uint count, [In, Out] PositionFix[] fixes);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimGetTruth(SimScenarioHandle scenario, uint capacity, out uint count, [In, Out] SimTruth[] truth);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate Result SimGetJoints(SimScenarioHandle scenario, uint userId, uint capacity, out uint count, [In, Out] double[] xyz);
        [UnmanagedFunctionPointer(CallingConvention.Cdecl)] public delegate IntPtr SimJointName(SimScenarioHandle scenario, uint userId, uint index);
    }

    /// <summary>The loaded plugin: version negotiation and the table as delegates.</summary>
    public static class Plugin
    {
        /// <summary>The table version this binding is written against (COMOCAP_PLUGIN_API_VERSION).</summary>
        public static readonly uint ApiVersion = MakeVersion(TableVersion.Major, TableVersion.Minor, 0);
        /// <summary>The name for DllImport: libcomocap_plugin.so, comocap_plugin.dll, libcomocap_plugin.dylib.</summary>
        public const string LibraryName = "comocap_plugin";

        public static uint MakeVersion(uint major, uint minor, uint patch) { return (major << 22) | (minor << 12) | patch; }
        public static uint VersionMajor(uint v) { return (v >> 22) & 0x3FFu; }
        public static uint VersionMinor(uint v) { return (v >> 12) & 0x3FFu; }

        [DllImport(LibraryName, CallingConvention = CallingConvention.Cdecl)]
        private static extern Result comocap_plugin_get_api(uint requestedVersion, out IntPtr table);

        private static readonly object loadLock = new object();
        private static volatile bool loaded;
        /// <summary>The negotiated version and the size of the table the plugin filled.</summary>
        public static uint NegotiatedVersion { get; private set; }
        public static uint TableSize { get; private set; }

        internal static Fn.GetVersion getVersion;
        internal static Fn.GetString getVersionString;
        internal static Fn.ResultToString resultToString;
        internal static Fn.RigCreate rigCreate;
        internal static Fn.Destroy rigDestroy, trackerDestroy, inboxDestroy;
        internal static Fn.RigAddUser rigAddUser;
        internal static Fn.RigAddTransceiver rigAddTransceiver;
        internal static Fn.RigLoadJson rigLoadJson;
        internal static Fn.RigGetCounts rigGetCounts;
        internal static Fn.RigLastError rigLastError;
        internal static Fn.MethodName methodName;
        internal static Fn.MethodFromName methodFromName;
        internal static Fn.TrackerCreate trackerCreate;
        internal static Fn.TrackerLastError trackerLastError;
        internal static Fn.TrackerPushRanges trackerPushRanges;
        internal static Fn.TrackerPushFix trackerPushFix;
        internal static Fn.TrackerSetInitialState trackerSetInitialState;
        internal static Fn.TrackerAdvance trackerAdvance;
        internal static Fn.TrackerTime trackerTime;
        internal static Fn.TrackerGetState trackerGetState;
        internal static Fn.TrackerGetStates trackerGetStates;
        internal static Fn.TrackerGetRelative trackerGetRelative;
        internal static Fn.TrackerLocate trackerLocate;
        internal static Fn.TrackerLocateRelative trackerLocateRelative;
        internal static Fn.TrackerGetDiagnostics trackerGetDiagnostics;
        internal static Fn.TrackerGetUserStatus trackerGetUserStatus;
        internal static Fn.InboxCreate inboxCreate;
        internal static Fn.InboxPushRanges inboxPushRanges;
        internal static Fn.InboxDrain inboxDrain;
        internal static Fn.InboxGetStats inboxGetStats;
        internal static Fn.InboxLastError inboxLastError;
        internal static Fn.SimCreateBvh simCreateBvh;
        internal static Fn.SimCreateCsv simCreateCsv;
        internal static Fn.Destroy simDestroy;
        internal static Fn.SimLastError simLastError;
        internal static Fn.SimGetInfo simGetInfo;
        internal static Fn.SimCreateRig simCreateRig;
        internal static Fn.SimStep simStep;
        internal static Fn.SimReset simReset;
        internal static Fn.SimGetRanges simGetRanges;
        internal static Fn.SimGetFixes simGetFixes;
        internal static Fn.SimGetTruth simGetTruth;
        internal static Fn.SimGetJoints simGetJoints;
        internal static Fn.SimJointName simJointName;
        internal static Fn.GetString threadLastError;

        /// <summary>comocap_thread_last_error: the details of this thread's latest failed create.</summary>
        public static string ThreadLastError { get { Load(); return Marshal.PtrToStringAnsi(threadLastError()); } }

        /// <summary>Whether the plugin's table has the simulator (1.1, comocap_sim.h).</summary>
        public static bool HasSimulator { get { Load(); return simCreateBvh != null; } }

        /// <summary>Asks the plugin for a table version without loading it into the binding: the
        /// negotiated version, or a ComocapException (VersionUnsupported for another major).</summary>
        public static uint Negotiate(uint requestedVersion)
        {
            IntPtr table;
            Result r = comocap_plugin_get_api(requestedVersion, out table);
            if (r < 0) throw new ComocapException(r, "the plugin refused table version " +
                VersionMajor(requestedVersion) + "." + VersionMinor(requestedVersion));
            return (uint)Marshal.ReadInt32(table, 4);
        }

        /// <summary>Loads the table (once; later calls return at once). Any thread.</summary>
        public static void Load()
        {
            if (loaded) return;
            lock (loadLock)
            {
                if (loaded) return;
                IntPtr tablePtr;
                Result r = comocap_plugin_get_api(ApiVersion, out tablePtr);
                if (r < 0) throw new ComocapException(r, "the plugin refused table version " +
                    VersionMajor(ApiVersion) + "." + VersionMinor(ApiVersion));
                NativeTable t = (NativeTable)Marshal.PtrToStructure(tablePtr, typeof(NativeTable));
                // The whole 2.0 table is the minimum (minor 0 of the major this binding is generated for).
                if (t.StructSize < Marshal.SizeOf(typeof(NativeTable)))
                    throw new ComocapException(Result.ErrorVersionUnsupported,
                        "the plugin's table has " + t.StructSize + " bytes, the binding needs " + Marshal.SizeOf(typeof(NativeTable)));
                NegotiatedVersion = t.Version;
                TableSize = t.StructSize;
                getVersion = Bind<Fn.GetVersion>(t.GetVersion);
                getVersionString = Bind<Fn.GetString>(t.GetVersionString);
                resultToString = Bind<Fn.ResultToString>(t.ResultToString);
                rigCreate = Bind<Fn.RigCreate>(t.RigCreate);
                rigDestroy = Bind<Fn.Destroy>(t.RigDestroy);
                rigAddUser = Bind<Fn.RigAddUser>(t.RigAddUser);
                rigAddTransceiver = Bind<Fn.RigAddTransceiver>(t.RigAddTransceiver);
                rigLoadJson = Bind<Fn.RigLoadJson>(t.RigLoadJson);
                rigGetCounts = Bind<Fn.RigGetCounts>(t.RigGetCounts);
                rigLastError = Bind<Fn.RigLastError>(t.RigLastError);
                methodName = Bind<Fn.MethodName>(t.MethodName);
                methodFromName = Bind<Fn.MethodFromName>(t.MethodFromName);
                trackerCreate = Bind<Fn.TrackerCreate>(t.TrackerCreate);
                trackerDestroy = Bind<Fn.Destroy>(t.TrackerDestroy);
                trackerLastError = Bind<Fn.TrackerLastError>(t.TrackerLastError);
                trackerPushRanges = Bind<Fn.TrackerPushRanges>(t.TrackerPushRanges);
                trackerPushFix = Bind<Fn.TrackerPushFix>(t.TrackerPushFix);
                trackerSetInitialState = Bind<Fn.TrackerSetInitialState>(t.TrackerSetInitialState);
                trackerAdvance = Bind<Fn.TrackerAdvance>(t.TrackerAdvance);
                trackerTime = Bind<Fn.TrackerTime>(t.TrackerTime);
                trackerGetState = Bind<Fn.TrackerGetState>(t.TrackerGetState);
                trackerGetStates = Bind<Fn.TrackerGetStates>(t.TrackerGetStates);
                trackerGetRelative = Bind<Fn.TrackerGetRelative>(t.TrackerGetRelative);
                trackerLocate = Bind<Fn.TrackerLocate>(t.TrackerLocate);
                trackerLocateRelative = Bind<Fn.TrackerLocateRelative>(t.TrackerLocateRelative);
                trackerGetDiagnostics = Bind<Fn.TrackerGetDiagnostics>(t.TrackerGetDiagnostics);
                trackerGetUserStatus = Bind<Fn.TrackerGetUserStatus>(t.TrackerGetUserStatus);
                inboxCreate = Bind<Fn.InboxCreate>(t.InboxCreate);
                inboxDestroy = Bind<Fn.Destroy>(t.InboxDestroy);
                inboxPushRanges = Bind<Fn.InboxPushRanges>(t.InboxPushRanges);
                inboxDrain = Bind<Fn.InboxDrain>(t.InboxDrain);
                inboxGetStats = Bind<Fn.InboxGetStats>(t.InboxGetStats);
                inboxLastError = Bind<Fn.InboxLastError>(t.InboxLastError);
                simCreateCsv = Bind<Fn.SimCreateCsv>(t.SimScenarioCreateCsv);
                simDestroy = Bind<Fn.Destroy>(t.SimScenarioDestroy);
                simLastError = Bind<Fn.SimLastError>(t.SimScenarioLastError);
                simGetInfo = Bind<Fn.SimGetInfo>(t.SimScenarioGetInfo);
                simCreateRig = Bind<Fn.SimCreateRig>(t.SimScenarioCreateRig);
                simStep = Bind<Fn.SimStep>(t.SimScenarioStep);
                simReset = Bind<Fn.SimReset>(t.SimScenarioReset);
                simGetRanges = Bind<Fn.SimGetRanges>(t.SimScenarioGetRanges);
                simGetFixes = Bind<Fn.SimGetFixes>(t.SimScenarioGetFixes);
                simGetTruth = Bind<Fn.SimGetTruth>(t.SimScenarioGetTruth);
                simGetJoints = Bind<Fn.SimGetJoints>(t.SimScenarioGetJoints);
                simJointName = Bind<Fn.SimJointName>(t.SimScenarioJointName);
                simCreateBvh = Bind<Fn.SimCreateBvh>(t.SimScenarioCreateBvh); // last: HasSimulator
                threadLastError = Bind<Fn.GetString>(t.ThreadLastError);
                loaded = true;
            }
        }

        private static T Bind<T>(IntPtr fn) where T : class
        {
            if (fn == IntPtr.Zero) throw new ComocapException(Result.ErrorRuntimeFailure, "the plugin's table has a NULL entry for " + typeof(T).Name);
            return (T)(object)Marshal.GetDelegateForFunctionPointer(fn, typeof(T));
        }

        /// <summary>The library version packed as COMOCAP_MAKE_VERSION, and as text.</summary>
        public static uint LibraryVersion { get { Load(); return getVersion(); } }
        public static string LibraryVersionString { get { Load(); return Marshal.PtrToStringAnsi(getVersionString()); } }

        /// <summary>"COMOCAP_ERROR_QUEUE_FULL" and so on.</summary>
        public static string ResultName(Result r)
        {
            if (!loaded) return r.ToString();
            return Marshal.PtrToStringAnsi(resultToString(r));
        }

        public static string MethodName(Method m) { Load(); return Marshal.PtrToStringAnsi(methodName(m)); }

        public static Method ParseMethod(string name)
        {
            Load();
            Method m;
            Result r = methodFromName(name, out m);
            if (r < 0) throw new ComocapException(r, "unknown method '" + name + "'");
            return m;
        }
    }

    // ---- handles ------------------------------------------------------------------------------

    public sealed class RigHandle : SafeHandleZeroOrMinusOneIsInvalid
    {
        public RigHandle() : base(true) { }
        internal RigHandle(IntPtr h) : base(true) { SetHandle(h); }
        protected override bool ReleaseHandle() { Plugin.rigDestroy(handle); return true; }
    }

    public sealed class TrackerHandle : SafeHandleZeroOrMinusOneIsInvalid
    {
        public TrackerHandle() : base(true) { }
        internal TrackerHandle(IntPtr h) : base(true) { SetHandle(h); }
        protected override bool ReleaseHandle() { Plugin.trackerDestroy(handle); return true; }
    }

    /// <summary>Holds a reference on its tracker's handle, so the tracker is destroyed after it.</summary>
    public sealed class InboxHandle : SafeHandleZeroOrMinusOneIsInvalid
    {
        private TrackerHandle tracker;
        public InboxHandle() : base(true) { }
        internal InboxHandle(IntPtr h, TrackerHandle owner) : base(true)
        {
            bool added = false;
            owner.DangerousAddRef(ref added);
            tracker = owner;
            SetHandle(h);
        }
        protected override bool ReleaseHandle()
        {
            Plugin.inboxDestroy(handle);
            if (tracker != null) tracker.DangerousRelease();
            return true;
        }
    }

    public sealed class SimScenarioHandle : SafeHandleZeroOrMinusOneIsInvalid
    {
        public SimScenarioHandle() : base(true) { }
        internal SimScenarioHandle(IntPtr h) : base(true) { SetHandle(h); }
        protected override bool ReleaseHandle() { Plugin.simDestroy(handle); return true; }
    }

    // ---- objects ------------------------------------------------------------------------------

    /// <summary>Who wears which transceiver, and the fixed ones in the room. Build it, create
    /// trackers from it (they copy it), then dispose it.</summary>
    public sealed class Rig : IDisposable
    {
        public const uint EnvironmentUser = uint.MaxValue;
        internal readonly RigHandle Handle;

        internal Rig(RigHandle handle) { Handle = handle; }

        public Rig()
        {
            Plugin.Load();
            IntPtr h;
            Result r = Plugin.rigCreate(out h);
            if (r < 0) throw new ComocapException(r, "rig_create");
            Handle = new RigHandle(h);
        }

        public void Dispose() { Handle.Dispose(); }

        private void Check(Result r) { if (r < 0) throw new ComocapException(r, Marshal.PtrToStringAnsi(Plugin.rigLastError(Handle))); }

        public void AddUser(uint userId, string name)
        {
            IntPtr text = name == null ? IntPtr.Zero : Marshal.StringToHGlobalAnsi(name);
            try
            {
                UserInfo info = new UserInfo();
                info.Type = StructureType.RigUserInfo;
                info.UserId = userId;
                info.Name = text;
                Check(Plugin.rigAddUser(Handle, ref info));
            }
            finally { if (text != IntPtr.Zero) Marshal.FreeHGlobal(text); }
        }

        /// <summary>A transceiver worn by a user.</summary>
        public void AddBodyTransceiver(uint transceiverId, uint userId, string name)
        {
            Add(transceiverId, userId, name, new Double3(), 0.0);
        }

        /// <summary>A transceiver fixed in the room at a surveyed position.</summary>
        public void AddAnchor(uint transceiverId, Double3 position, double positionSigma, string name)
        {
            Add(transceiverId, EnvironmentUser, name, position, positionSigma);
        }

        private void Add(uint transceiverId, uint userId, string name, Double3 position, double sigma)
        {
            IntPtr text = name == null ? IntPtr.Zero : Marshal.StringToHGlobalAnsi(name);
            try
            {
                TransceiverInfo info = new TransceiverInfo();
                info.Type = StructureType.RigTransceiverInfo;
                info.TransceiverId = transceiverId;
                info.UserId = userId;
                info.Name = text;
                info.Position = position;
                info.PositionSigma = sigma;
                Check(Plugin.rigAddTransceiver(Handle, ref info));
            }
            finally { if (text != IntPtr.Zero) Marshal.FreeHGlobal(text); }
        }

        public void LoadJson(string path) { Check(Plugin.rigLoadJson(Handle, path)); }

        public void GetCounts(out uint users, out uint bodyTransceivers, out uint environmentTransceivers)
        {
            Check(Plugin.rigGetCounts(Handle, out users, out bodyTransceivers, out environmentTransceivers));
        }
    }

    /// <summary>The cooperative EKF. Not internally synchronised: call it from one thread.</summary>
    public sealed class Tracker : IDisposable
    {
        internal readonly TrackerHandle Handle;

        public Tracker(Rig rig) : this(rig, TrackerConfig.Defaults()) { }

        public Tracker(Rig rig, TrackerConfig config)
        {
            Plugin.Load();
            IntPtr h;
            Result r = Plugin.trackerCreate(rig.Handle, ref config, out h);
            if (r < 0) throw new ComocapException(r, Marshal.PtrToStringAnsi(Plugin.rigLastError(rig.Handle)));
            Handle = new TrackerHandle(h);
        }

        public void Dispose() { Handle.Dispose(); }

        /// <summary>The message of the last failed call, "" after a success.</summary>
        public string LastError { get { return Marshal.PtrToStringAnsi(Plugin.trackerLastError(Handle)); } }

        private void Check(Result r) { if (r < 0) throw new ComocapException(r, LastError); }

        /// <summary>Queues ranges[0..count) for the next Advance; all or none (see comocap.h).</summary>
        public void PushRanges(RangeMeasurement[] ranges, int count)
        {
            if (ranges == null || count < 0 || count > ranges.Length) throw new ArgumentOutOfRangeException("count");
            Check(Plugin.trackerPushRanges(Handle, ranges, (uint)count));
        }

        public void PushFix(ref PositionFix fix) { Check(Plugin.trackerPushFix(Handle, ref fix)); }

        public void SetInitialState(uint transceiverId, Double3 position, Double3 velocity, double positionSigma, double velocitySigma)
        {
            Check(Plugin.trackerSetInitialState(Handle, transceiverId, ref position, ref velocity, positionSigma, velocitySigma));
        }

        public void Advance(double t) { Check(Plugin.trackerAdvance(Handle, t)); }

        /// <summary>The tracker's time (s), NaN before the first Advance.</summary>
        public double Time { get { return Plugin.trackerTime(Handle); } }

        /// <summary>Fills state; false (NotReady) while the transceiver has no estimate. Set
        /// state.Type once (TransceiverState.Init()).</summary>
        public bool TryGetState(uint transceiverId, ref TransceiverState state)
        {
            Result r = Plugin.trackerGetState(Handle, transceiverId, ref state);
            Check(r);
            return r == Result.Success;
        }

        /// <summary>Every body transceiver's estimate in rig order; returns the count. The array
        /// must hold that many, each with Type set (TransceiverState.Init()).</summary>
        public int GetStates(TransceiverState[] states)
        {
            uint count;
            Check(Plugin.trackerGetStates(Handle, (uint)(states == null ? 0 : states.Length), out count, states));
            return (int)count;
        }

        /// <summary>The vector from transceiver a to b with its covariance; false while either has no estimate.</summary>
        public bool TryGetRelative(uint a, uint b, ref RelativePosition relative)
        {
            Result r = Plugin.trackerGetRelative(Handle, a, b, ref relative);
            Check(r);
            return r == Result.Success;
        }

        /// <summary>comocap_tracker_locate: the estimate predicted to a display time (at or after
        /// Time). Returns Success, Extrapolated (more than 0.1 s ahead: still the prediction) or
        /// NotReady (no estimate yet); throws for an error.</summary>
        public Result Locate(uint transceiverId, double time, ref TransceiverState state)
        {
            Result r = Plugin.trackerLocate(Handle, transceiverId, time, ref state);
            Check(r);
            return r;
        }

        /// <summary>comocap_tracker_locate_relative: the vector from a to b predicted to a display
        /// time; results as Locate.</summary>
        public Result LocateRelative(uint a, uint b, double time, ref RelativePosition relative)
        {
            Result r = Plugin.trackerLocateRelative(Handle, a, b, time, ref relative);
            Check(r);
            return r;
        }

        public void GetDiagnostics(ref StepDiagnostics diagnostics) { Check(Plugin.trackerGetDiagnostics(Handle, ref diagnostics)); }

        public void GetUserStatus(uint userId, ref UserStatus status) { Check(Plugin.trackerGetUserStatus(Handle, userId, ref status)); }
    }

    /// <summary>A bounded, lock-protected queue of ranges in front of one tracker. TryPush from any
    /// thread; Drain, Dispose and LastError on the tracker's thread.</summary>
    public sealed class Inbox : IDisposable
    {
        internal readonly InboxHandle Handle;

        public Inbox(Tracker tracker, uint capacity)
        {
            InboxConfig config = InboxConfig.Defaults();
            config.Capacity = capacity;
            IntPtr h;
            Result r = Plugin.inboxCreate(tracker.Handle, ref config, out h);
            if (r < 0) throw new ComocapException(r, "inbox_create with capacity " + capacity);
            Handle = new InboxHandle(h, tracker.Handle);
        }

        /// <summary>Stop the producers first.</summary>
        public void Dispose() { Handle.Dispose(); }

        /// <summary>Copies ranges[0..count) into the inbox; false when it is full (the whole batch
        /// is refused and counted in InboxStats.Dropped). Any thread.</summary>
        public bool TryPush(RangeMeasurement[] ranges, int count)
        {
            if (ranges == null || count < 0 || count > ranges.Length) throw new ArgumentOutOfRangeException("count");
            Result r = Plugin.inboxPushRanges(Handle, ranges, (uint)count);
            if (r == Result.ErrorQueueFull) return false;
            if (r < 0) throw new ComocapException(r, "inbox push");
            return true;
        }

        /// <summary>Moves every queued range into the tracker; returns how many it took. Ranges
        /// the tracker refused are counted in refused (message: LastError).</summary>
        public int Drain(out int refused)
        {
            uint delivered, refusedCount;
            Result r = Plugin.inboxDrain(Handle, out delivered, out refusedCount);
            if (r < 0) throw new ComocapException(r, "inbox drain");
            refused = (int)refusedCount;
            return (int)delivered;
        }

        /// <summary>Any thread. Set stats.Type once (InboxStats.Init()).</summary>
        public void GetStats(ref InboxStats stats)
        {
            Result r = Plugin.inboxGetStats(Handle, ref stats);
            if (r < 0) throw new ComocapException(r, "inbox stats");
        }

        public string LastError { get { return Marshal.PtrToStringAnsi(Plugin.inboxLastError(Handle)); } }
    }

    /// <summary>A simulated scenario (comocap_sim.h, table 1.1): real motion capture drives
    /// simulated transceivers; each Step gives a cycle's ranges, headset fixes and ground truth.
    /// Not internally synchronised: one thread at a time. Per-cycle calls fill caller-owned
    /// arrays (Type set once with the Init() helpers) and do not allocate.</summary>
    public sealed class Scenario : IDisposable
    {
        internal readonly SimScenarioHandle Handle;
        private Scenario(IntPtr h) { Handle = new SimScenarioHandle(h); }

        private static void RequireSimulator()
        {
            if (!Plugin.HasSimulator)
                throw new ComocapException(Result.ErrorVersionUnsupported, "the plugin's table " +
                    Plugin.VersionMajor(Plugin.NegotiatedVersion) + "." + Plugin.VersionMinor(Plugin.NegotiatedVersion) +
                    " has no simulator");
        }

        /// <summary>Two BVH files (person A and B). layout: "paper2", "room4", "room8", a JSON file,
        /// or null for room4; placementPath: a JSON placement or null for the built-in 13.</summary>
        public static Scenario CreateBvh(string bvhA, string bvhB, SimConfig options, string layout, string placementPath)
        {
            RequireSimulator();
            IntPtr layoutText = layout == null ? IntPtr.Zero : Marshal.StringToHGlobalAnsi(layout);
            IntPtr placementText = placementPath == null ? IntPtr.Zero : Marshal.StringToHGlobalAnsi(placementPath);
            try
            {
                options.Layout = layoutText;
                options.PlacementPath = placementText;
                IntPtr h;
                Result r = Plugin.simCreateBvh(bvhA, bvhB, ref options, out h);
                if (r < 0) throw new ComocapException(r, Plugin.ThreadLastError);
                return new Scenario(h);
            }
            finally
            {
                if (layoutText != IntPtr.Zero) Marshal.FreeHGlobal(layoutText);
                if (placementText != IntPtr.Zero) Marshal.FreeHGlobal(placementText);
            }
        }

        /// <summary>A CSV "time_s,user,transceiver,x,y,z" (docs/simulator.md).</summary>
        public static Scenario CreateCsv(string csvPath, SimConfig options, string layout)
        {
            RequireSimulator();
            IntPtr layoutText = layout == null ? IntPtr.Zero : Marshal.StringToHGlobalAnsi(layout);
            try
            {
                options.Layout = layoutText;
                options.PlacementPath = IntPtr.Zero;
                IntPtr h;
                Result r = Plugin.simCreateCsv(csvPath, ref options, out h);
                if (r < 0) throw new ComocapException(r, Plugin.ThreadLastError);
                return new Scenario(h);
            }
            finally { if (layoutText != IntPtr.Zero) Marshal.FreeHGlobal(layoutText); }
        }

        public void Dispose() { Handle.Dispose(); }

        public string LastError { get { return Marshal.PtrToStringAnsi(Plugin.simLastError(Handle)); } }

        private void Check(Result r) { if (r < 0) throw new ComocapException(r, LastError); }

        public SimInfo Info
        {
            get { SimInfo info = SimInfo.Init(); Check(Plugin.simGetInfo(Handle, ref info)); return info; }
        }

        /// <summary>A new rig with the scenario's users and transceivers (dispose it after
        /// creating the trackers).</summary>
        public Rig CreateRig()
        {
            IntPtr h;
            Check(Plugin.simCreateRig(Handle, out h));
            return new Rig(new RigHandle(h));
        }

        /// <summary>Generates the next cycle; false after the last one (EndOfStream).</summary>
        public bool Step(out double time)
        {
            Result r = Plugin.simStep(Handle, out time);
            Check(r);
            return r == Result.Success;
        }

        public void Reset() { Check(Plugin.simReset(Handle)); }

        /// <summary>How many ranges this cycle has (the first call of the two-call idiom).</summary>
        public int RangeCount()
        {
            uint count;
            Check(Plugin.simGetRanges(Handle, 0u, out count, null));
            return (int)count;
        }

        /// <summary>Fills ranges with this cycle's ranges; returns the count. Each element's Type
        /// must be RangeMeasurement; throws SizeInsufficient if the array is too short.</summary>
        public int GetRanges(RangeMeasurement[] ranges)
        {
            uint count;
            Check(Plugin.simGetRanges(Handle, (uint)ranges.Length, out count, ranges));
            return (int)count;
        }

        /// <summary>This cycle's headset fixes (Type PositionFix); returns the count.</summary>
        public int GetFixes(PositionFix[] fixes)
        {
            uint count;
            Check(Plugin.simGetFixes(Handle, (uint)fixes.Length, out count, fixes));
            return (int)count;
        }

        /// <summary>Every body transceiver's true position at this cycle (Type SimTruth), rig order.</summary>
        public int GetTruth(SimTruth[] truth)
        {
            uint count;
            Check(Plugin.simGetTruth(Handle, (uint)truth.Length, out count, truth));
            return (int)count;
        }

        /// <summary>A user's true joint positions as x,y,z triples; returns the joint count
        /// (xyz must hold 3 per joint; an empty array asks the count).</summary>
        public int GetJoints(uint userId, double[] xyz)
        {
            uint count;
            Check(Plugin.simGetJoints(Handle, userId, (uint)(xyz.Length / 3), out count, xyz.Length == 0 ? null : xyz));
            return (int)count;
        }

        /// <summary>The BVH name of a user's joint, null for a bad user id or index.</summary>
        public string JointName(uint userId, uint index)
        {
            IntPtr name = Plugin.simJointName(Handle, userId, index);
            return name == IntPtr.Zero ? null : Marshal.PtrToStringAnsi(name);
        }
    }
}
