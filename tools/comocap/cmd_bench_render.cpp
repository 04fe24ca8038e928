// `comocap bench render --json FILE`: frames per second of the renderer on OSMesa (llvmpipe) with the
// two sample avatars skinned on the GPU and the floor, at 512x512 and 1024x1024. Each size: a
// warm-up, then several timed runs of draw + glFinish; the median run is reported, with the spread
// and, as a same-run baseline, the floor-only frame rate.
#include "command.hpp"

#if COMOCAP_HAVE_RENDER
#include <stdlib.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "avatar/gltf_import.hpp"
#include "render/context.hpp"
#include "render/pose.hpp"
#include "render/renderer.hpp"

namespace {

using namespace comocap;
using namespace comocap::render;

struct BenchOptions {
  std::string json_path;
  std::vector<std::string> avatars;
  int runs = 7, frames = 120;
};

struct Measured {
  double median = 0, low = 0, high = 0;
  double cpu_ms_per_frame = 0;  // process CPU time (all threads) per frame, median run
};

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

Measured time_frames(Renderer& r, Scene& scene, std::vector<AvatarInstance>& inst, const BenchOptions& o) {
  auto frame = [&](int k) {
    // A moving scene, so that nothing can be cached between frames: the avatars turn slowly.
    for (size_t i = 0; i < inst.size(); ++i) {
      const float a = 0.01f * k + (i ? float(M_PI) : 0.0f);
      Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
      m.topLeftCorner<3, 3>() = Eigen::AngleAxisf(a, Eigen::Vector3f::UnitY()).toRotationMatrix();
      m(0, 3) = i ? 0.45f : -0.45f;
      inst[i].room_from_avatar = m;
    }
    const Status s = r.draw(scene);
    if (!s) throw std::runtime_error(s.message());
    r.finish();
  };
  for (int k = 0; k < 20; ++k) frame(k);
  std::vector<std::pair<double, double>> runs;  // fps, CPU ms per frame
  for (int run = 0; run < o.runs; ++run) {
    const double c0 = process_cpu_seconds();
    const auto t0 = std::chrono::steady_clock::now();
    for (int k = 0; k < o.frames; ++k) frame(k);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    runs.push_back({o.frames / s, 1000.0 * (process_cpu_seconds() - c0) / o.frames});
  }
  std::sort(runs.begin(), runs.end());
  return {runs[runs.size() / 2].first, runs.front().first, runs.back().first, runs[runs.size() / 2].second};
}

// The baseline: about 49k plain triangles (one rigid, untextured grid facing the camera, none
// culled), the probe figure in docs/renderer.md (102 fps at 512x512 with 2 threads on an idle
// machine). Its frame rate in the same run, under the same load, makes the ratio meaningful.
avatar::Model plain_triangle_grid(size_t* triangles) {
  avatar::Model m;
  m.source = "49k-triangle grid";
  avatar::Node node;
  node.name = "grid";
  node.mesh = 0;
  m.nodes.push_back(node);
  avatar::Mesh mesh;
  avatar::Primitive p;
  const int n = 157;  // 156 x 156 quads x 2 = 48,672 triangles
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      p.positions.push_back(Eigen::Vector3f(-0.8f + 1.6f * x / (n - 1), 0.1f + 1.6f * y / (n - 1), 0.0f));
      p.normals.push_back(Eigen::Vector3f::UnitZ());
    }
  for (int y = 0; y + 1 < n; ++y)
    for (int x = 0; x + 1 < n; ++x) {
      const uint32_t a = y * n + x, b = a + 1, c = a + n, d = c + 1;
      p.indices.insert(p.indices.end(), {a, b, d, a, d, c});
    }
  *triangles = p.indices.size() / 3;
  mesh.primitives.push_back(p);
  m.meshes.push_back(mesh);
  return m;
}

int run_bench(const BenchOptions& o) {
  // The setting: llvmpipe with two rasteriser threads, unless the caller chose otherwise.
  setenv("LP_NUM_THREADS", "2", 0);
  std::vector<avatar::Model> models(o.avatars.size());
  for (size_t i = 0; i < o.avatars.size(); ++i) {
    const Status s = avatar::load_avatar(o.avatars[i], &models[i]);
    if (!s) {
      std::fprintf(stderr, "comocap bench render: %s\n", s.message().c_str());
      return tool::kExitBadInput;
    }
  }
  std::unique_ptr<GlContext> context;
  Status s = create_osmesa_context(OsmesaOptions{}, &context);
  if (!s) {
    std::fprintf(stderr, "comocap bench render: %s\n", s.message().c_str());
    return tool::kExitFailure;
  }
  std::unique_ptr<Renderer> r;
  s = Renderer::create(*context, RendererOptions{}, &r);
  if (!s) {
    std::fprintf(stderr, "comocap bench render: %s\n", s.message().c_str());
    return tool::kExitFailure;
  }
  std::vector<std::vector<Eigen::Matrix4f>> local(models.size()), world(models.size()), skinning(models.size());
  std::vector<AvatarInstance> inst(models.size());
  size_t triangles = 0;
  for (size_t i = 0; i < models.size(); ++i) {
    int id = -1;
    s = r->add_avatar(models[i], &id);
    if (!s) {
      std::fprintf(stderr, "comocap bench render: %s\n", s.message().c_str());
      return tool::kExitBadInput;
    }
    triangles += r->triangle_count(id);
    rest_local_matrices(models[i], &local[i]);
    (void)world_matrices(models[i], local[i], &world[i]);
    (void)bend_arms(models[i], ArmBend{}, &local[i], &world[i]);  // a posed frame, not the bind pose
    skinning_matrices(models[i], world[i], &skinning[i]);
    inst[i].avatar = id;
    inst[i].skin_matrices = skinning[i].data(), inst[i].skin_matrix_count = skinning[i].size();
    inst[i].node_world = world[i].data(), inst[i].node_world_count = world[i].size();
  }
  size_t baseline_triangles = 0;
  const avatar::Model grid = plain_triangle_grid(&baseline_triangles);
  int grid_id = -1;
  s = r->add_avatar(grid, &grid_id);
  if (!s) {
    std::fprintf(stderr, "comocap bench render: %s\n", s.message().c_str());
    return tool::kExitFailure;
  }
  const Eigen::Matrix4f identity = Eigen::Matrix4f::Identity();
  std::vector<AvatarInstance> grid_inst(1);
  grid_inst[0].avatar = grid_id, grid_inst[0].node_world = &identity, grid_inst[0].node_world_count = 1;
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  scene.avatars = inst.data(), scene.avatar_count = inst.size();
  nlohmann::json out;
  out["gl_renderer"] = context->gl_renderer();
  out["gl_version"] = context->gl_version();
  out["triangles"] = triangles;
  out["baseline_plain_triangles"] = baseline_triangles;
  out["lp_num_threads"] = std::getenv("LP_NUM_THREADS");
  out["runs"] = o.runs;
  double load[3] = {0, 0, 0};
  if (getloadavg(load, 3) > 0) out["load_average_1min"] = load[0];
  out["frames_per_run"] = o.frames;
  std::printf("renderer %s, %s, LP_NUM_THREADS=%s\n", context->gl_renderer().c_str(), context->gl_version().c_str(),
              std::getenv("LP_NUM_THREADS"));
  std::printf("load average %.2f (others' work on the same cores lowers these figures)\n", load[0]);
  std::printf("%zu avatar triangles + floor; %d runs of %d frames (draw + glFinish), median [min, max]\n", triangles,
              o.runs, o.frames);
  for (int size : {512, 1024}) {
    s = r->resize(size, size);
    if (!s) {
      std::fprintf(stderr, "comocap bench render: %s\n", s.message().c_str());
      return tool::kExitFailure;
    }
    const Measured avatars = time_frames(*r, scene, inst, o);
    Scene empty = scene;
    empty.avatar_count = 0;
    const Measured floor_only = time_frames(*r, empty, inst, o);
    Scene plain = scene;
    plain.avatars = grid_inst.data(), plain.avatar_count = 1, plain.floor = false;
    std::vector<AvatarInstance> unused;
    const Measured baseline = time_frames(*r, plain, unused, o);
    const std::string key = "fps_" + std::to_string(size);
    out[key] = avatars.median;
    out[key + "_min"] = avatars.low;
    out[key + "_max"] = avatars.high;
    out[key + "_floor_only"] = floor_only.median;
    out[key + "_cpu_ms_per_frame"] = avatars.cpu_ms_per_frame;
    out[key + "_baseline_plain"] = baseline.median;
    out[key + "_ratio_to_baseline"] = avatars.median / baseline.median;
    std::printf("%4dx%-4d  %7.1f fps [%.1f, %.1f]  %.2f CPU ms/frame   floor only %7.1f fps   %zu plain triangles %7.1f fps"
                "   ratio to plain %.2f\n",
                size, size, avatars.median, avatars.low, avatars.high, avatars.cpu_ms_per_frame, floor_only.median,
                baseline_triangles, baseline.median, avatars.median / baseline.median);
  }
  if (!o.json_path.empty()) {
    std::ofstream f(o.json_path);
    if (!(f << out.dump(2) << "\n")) {
      std::fprintf(stderr, "comocap bench render: cannot write %s\n", o.json_path.c_str());
      return tool::kExitFailure;
    }
    std::printf("wrote %s\n", o.json_path.c_str());
  }
  return tool::kExitOk;
}

const tool::Register kBenchRender("bench", "render", "frames per second of the off-screen renderer (two skinned avatars)",
                                  [](CLI::App& sub) {
  auto o = std::make_shared<BenchOptions>();
  o->avatars = {std::string(COMOCAP_SOURCE_DIR) + "/samples/data/avatars/human-male.glb",
                std::string(COMOCAP_SOURCE_DIR) + "/samples/data/avatars/cryptovoxels_vrm0.vrm"};
  sub.add_option("--json", o->json_path, "write the figures as JSON to this file");
  sub.add_option("--avatar", o->avatars, "avatars to draw (default: the two samples)")->delimiter(',');
  sub.add_option("--runs", o->runs, "timed runs per size (median reported)")->check(CLI::Range(1, 100));
  sub.add_option("--frames", o->frames, "frames per run")->check(CLI::Range(1, 100000));
  return std::function<int()>([o] { return run_bench(*o); });
});

}  // namespace
#else
#include <cstdio>
namespace {
const comocap::tool::Register kBenchRender("bench", "render", "(not built: COMOCAP_BUILD_RENDER=OFF)", [](CLI::App&) {
  return std::function<int()>([] {
    std::fprintf(stderr, "comocap bench render: this build has no renderer (COMOCAP_BUILD_RENDER=OFF)\n");
    return comocap::tool::kExitFailure;
  });
});
}  // namespace
#endif
