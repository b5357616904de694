// wsnerf render: renders the views of a trained run (its checkpoint) as PNG: test views at their
// poses, or training views as their sharp estimates (the middle virtual camera for bad-nerf).

#include <cstdio>
#include <string>

#include "apps/cli.h"
#include "apps/commands.h"
#include "methods/run_method.h"

namespace wsnerf {

int RunRenderCommand(int argc, char** argv) {
  CLI::App app("Render the test or training views of a trained run", argv[0]);
  std::string run_dir, split = "test", out_dir;
  int threads = 0;
  app.add_option("--run", run_dir, "Run directory (holds config.json and checkpoints/)")
      ->required();
  app.add_option("--split", split, "test | train")->capture_default_str();
  app.add_option("--out", out_dir, "Output folder (default: RUN/renders/<split>)");
  AddThreadsOption(app, &threads);
  return ParseAndRun(app, argc, argv, [&] {
    ApplyThreads(threads);
    const std::vector<std::string> written = RenderRun(run_dir, split, out_dir);
    for (const std::string& path : written) std::printf("%s\n", path.c_str());
    std::printf("rendered %zu views\n", written.size());
    return kExitOk;
  });
}

}  // namespace wsnerf
