#include <OpenImageIO/oiioversion.h>
#include <ceres/version.h>
#include <opencv2/core/version.hpp>

#include <cstdio>
#include <sstream>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/environment.h"
#include "core/process.h"
#include "engine/field/mixed_precision.h"

namespace wsnerf {
namespace {

// The first line of `colmap help` that names COLMAP, or "" when the program is not on PATH.
std::string ColmapVersion() {
  const ProcessResult r =
      RunCommandCapture("QT_QPA_PLATFORM=offscreen colmap help", StderrTo::kDiscard);
  std::istringstream lines(r.output);
  std::string line;
  while (std::getline(lines, line)) {
    if (line.find("COLMAP") == std::string::npos) continue;
    while (!line.empty() && line.back() == '\r') line.pop_back();
    return line;
  }
  return "";
}

}  // namespace

int RunVersionCommand(int argc, char** argv) {
  CLI::App app("Print the versions of wsnerf and of the libraries it runs on", argv[0]);
  bool json = false;
  app.add_flag("--json", json, "Print one JSON object instead of text");
  return ParseAndRun(app, argc, argv, [&] {
    const std::string colmap = ColmapVersion();
    Json info = EnvironmentJson("cpu");
    info["opencv"] = CV_VERSION;
    info["openimageio"] = OIIO_VERSION_STRING;
    info["ceres"] = CERES_VERSION_STRING;
    info["colmap"] = colmap.empty() ? "not found" : colmap;
    info["precision"] = PrecisionJson("auto");
#if defined(WSNERF_HAVE_CUDA)
    info["cuda_build"] = true;
#else
    info["cuda_build"] = false;
#endif
    if (json) {
      std::printf("%s\n", info.dump(2).c_str());
      return kExitOk;
    }
    std::printf("wsnerf %s (git %s)\n", ProjectVersion().c_str(), GitCommit().c_str());
    std::printf("  libtorch     %s\n", LibtorchVersion().c_str());
    std::printf("  BLAS         %s\n", BlasLibrary().c_str());
    std::printf("  OpenCV       %s\n", CV_VERSION);
    std::printf("  OpenImageIO  %s\n", OIIO_VERSION_STRING);
    std::printf("  Ceres        %s\n", CERES_VERSION_STRING);
    std::printf("  colmap       %s\n", colmap.empty() ? "not found on PATH" : colmap.c_str());
    std::printf("  threads      %d\n", NumThreads());
    std::printf("  pools        %s\n", ThreadPoolSettings().c_str());
    std::printf("  CPU tensors  %s\n", CpuAllocatorJson().at("name").get<std::string>() == "cache"
                                          ? "cache (>= 1 MB; WSNERF_CPU_ALLOCATOR=default: glibc)"
                                          : "default (glibc's heap)");
    std::printf("  device       cpu\n");
    std::printf("  MLP matmuls  auto -> %s (cpu native bf16 %s, oneDNN %s)\n",
                info["precision"]["resolved"].get<std::string>().c_str(),
                info["precision"]["cpu_native_bf16"].get<bool>() ? "yes" : "no",
                info["precision"]["onednn"].get<bool>() ? "yes" : "no");
    return kExitOk;
  });
}

}  // namespace wsnerf
