#include <cstdio>
#include <string>
#include <vector>

#include "apps/cli.h"
#include "apps/commands.h"

namespace wsnerf {

int RunHelpCommand(int argc, char** argv) {
  if (argc >= 2 && argv != nullptr && std::string(argv[1]) != "--help" &&
      std::string(argv[1]) != "-h") {
    const Command* command = FindCommand(argv[1]);
    if (command == nullptr) {
      std::fprintf(stderr, "error: unknown subcommand '%s'. Run 'wsnerf help' for the list.\n",
                   argv[1]);
      return kExitUserError;
    }
    std::string program = std::string("wsnerf ") + command->name;
    std::string flag = "--help";
    std::vector<char*> args = {program.data(), flag.data()};
    return command->run(2, args.data());
  }
  std::printf(
      "wsnerf: a reproducible benchmark harness for deblurring neural radiance fields\n\n"
      "Usage: wsnerf <subcommand> [options]   (wsnerf <subcommand> --help for its options)\n\n"
      "Subcommands:\n");
  for (const Command& command : Commands()) {
    std::printf("  %-13s %s\n", command.name, command.summary);
  }
  std::printf("\nExit codes: 0 success, 1 internal error, 2 bad input (the message names it).\n");
  return kExitOk;
}

}  // namespace wsnerf
