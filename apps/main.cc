// wsnerf: one executable, one table of subcommands (apps/commands.cc).

#include <c10/util/Exception.h>

#include <cstring>
#include <iostream>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"
#include "core/environment.h"
#include "core/error.h"

// The program allocates through jemalloc (linked here, apps/CMakeLists.txt). glibc's heap, with
// mmap and trimming off so that a step's gigabytes are not re-faulted (core/environment.cc),
// fragmented once the occupancy grid made every step's sizes differ: bad-nerf on a tiny scene
// peaked at 0.46 GB at 300 steps and 1.25 GB at 1200 (free heap bytes 187 -> 589 MB, in-use
// 80 -> 103 MB). jemalloc's size classes reuse the freed blocks: 0.42 and 0.47 GB, the same
// speed (50 vs 51 s at 300 steps) and bit-identical results. Its decay is off for the same
// reason trimming is: memory freed at the end of a step is used again by the next one.
extern "C" {
const char* malloc_conf = "dirty_decay_ms:-1,muzzy_decay_ms:-1";
}

int main(int argc, char** argv) {
  using namespace wsnerf;
  ReexecWithQuietThreadPools(argv);
  if (argc < 2) {
    RunHelpCommand(0, nullptr);
    return kExitUserError;
  }
  std::string name = argv[1];
  if (name == "--help" || name == "-h") name = "help";
  if (name == "--version") name = "version";
  const Command* command = FindCommand(name);
  if (command == nullptr) {
    std::cerr << "error: unknown subcommand '" << name << "'. Run 'wsnerf help' for the list.\n";
    return kExitUserError;
  }
  // The subcommand sees argv[0] = "wsnerf <name>" and its own arguments.
  std::string program = "wsnerf " + name;
  std::vector<char*> args;
  args.push_back(program.data());
  for (int i = 2; i < argc; ++i) args.push_back(argv[i]);
  try {
    ConfigureProcess();  // --threads N of a subcommand may lower it afterwards
    return command->run(static_cast<int>(args.size()), args.data());
  } catch (const UserError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitUserError;
  } catch (const c10::Error& e) {
    std::cerr << "internal error (libtorch): " << e.what_without_backtrace() << "\n";
    return kExitInternalError;
  } catch (const std::exception& e) {
    std::cerr << "internal error: " << e.what() << "\n";
    return kExitInternalError;
  }
}
