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
