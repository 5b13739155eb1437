// Ingest throughput: Patina's streaming readers vs OpenMesh's (IO::read_mesh into a TriMesh)
// on the same files, in one process run so the ratio is meaningful on a shared machine.
//   ingest_bench [--repeat N] [--openmesh | --openmesh-only] FILE...
// Prints one line per file and reader: MB/s, triangles/s, wall and CPU seconds (best of N). Peak memory is
// measured per process with /usr/bin/time -v (tests/bench/ingest_bench.sh), not here.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include "ingest/ingest.h"

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// CPU seconds of this process: on a shared machine, wall time includes waiting for a core.
double cpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + ts.tv_nsec * 1e-9;
}

}  // namespace

int main(int argc, char** argv) {
  int repeat = 3;
  bool openmesh = false;
  bool only_openmesh = false;  // for a peak-RSS measurement of OpenMesh alone (/usr/bin/time -v)
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--repeat" && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
    else if (a == "--openmesh") openmesh = true;
    else if (a == "--openmesh-only") openmesh = only_openmesh = true;
    else files.push_back(a);
  }
  if (files.empty()) {
    std::fprintf(stderr, "usage: ingest_bench [--repeat N] [--openmesh | --openmesh-only] FILE...\n");
    return 64;
  }
  std::printf("%-16s %-9s %8s %8s %8s %9s %9s %12s\n", "file", "reader", "MB", "MB/s", "Mtri/s", "wall s", "cpu s",
              "MB/cpu-s");
  for (const std::string& f : files) {
    const double mb = static_cast<double>(std::filesystem::file_size(f)) / 1e6;
    double best = 1e30, best_cpu = 1e30;
    std::uint64_t tris = 0;
    for (int r = 0; r < (only_openmesh ? 0 : repeat); ++r) {
      const auto t0 = Clock::now();
      const double c0 = cpuSeconds();
      auto result = patina::bake::ingestMesh(f);
      const double s = since(t0);
      best_cpu = std::min(best_cpu, cpuSeconds() - c0);
      if (!result.isOk()) {
        std::fprintf(stderr, "%s\n", result.status().message().c_str());
        return 65;
      }
      tris = result->report.triangles;
      best = std::min(best, s);
    }
    const std::string leaf = std::filesystem::path(f).filename().string();
    if (!only_openmesh)
      std::printf("%-16s %-9s %8.1f %8.1f %8.2f %9.3f %9.3f %12.1f\n", leaf.c_str(), "patina", mb, mb / best,
                  static_cast<double>(tris) / best / 1e6, best, best_cpu, mb / best_cpu);
    if (!openmesh) continue;
    double om_best = 1e30, om_cpu = 1e30;
    std::size_t om_tris = 0;
    for (int r = 0; r < repeat; ++r) {
      OpenMesh::TriMesh_ArrayKernelT<> mesh;
      OpenMesh::IO::Options opt;
      const auto t0 = Clock::now();
      const double c0 = cpuSeconds();
      const bool ok = OpenMesh::IO::read_mesh(mesh, f, opt);
      const double s = since(t0);
      om_cpu = std::min(om_cpu, cpuSeconds() - c0);
      if (!ok) {
        std::fprintf(stderr, "OpenMesh could not read %s\n", f.c_str());
        break;
      }
      om_tris = mesh.n_faces();
      om_best = std::min(om_best, s);
    }
    if (om_best < 1e30) {
      std::printf("%-16s %-9s %8.1f %8.1f %8.2f %9.3f %9.3f %12.1f\n", leaf.c_str(), "openmesh", mb, mb / om_best,
                  static_cast<double>(om_tris) / om_best / 1e6, om_best, om_cpu, mb / om_cpu);
    }
  }
  return 0;
}
