#pragma once
// The table of `wsnerf` subcommands. Each subcommand lives in <name>_command.cc, parses its own
// options with CLI11 (see cli.h) and calls library code; main() only dispatches.

#include <string>
#include <vector>

namespace wsnerf {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);  // argv[0] is "wsnerf <name>"
};

// Subcommands that are built, in the order of SPEC section 9.
const std::vector<Command>& Commands();
const Command* FindCommand(const std::string& name);

int RunHelpCommand(int argc, char** argv);
int RunVersionCommand(int argc, char** argv);
int RunGenerateCommand(int argc, char** argv);
int RunColmapCommand(int argc, char** argv);
int RunNiqeFitCommand(int argc, char** argv);
int RunTrainCommand(int argc, char** argv);
int RunRenderCommand(int argc, char** argv);
int RunEvalCommand(int argc, char** argv);
int RunBenchCommand(int argc, char** argv);
int RunTablesCommand(int argc, char** argv);
int RunRegressCommand(int argc, char** argv);
int RunModelsCommand(int argc, char** argv);
int RunQuickCommand(int argc, char** argv);
int RunTrainDeblurCommand(int argc, char** argv);
int RunPlotCommand(int argc, char** argv);
int RunReportCommand(int argc, char** argv);
int RunAdapterCommand(int argc, char** argv);

}  // namespace wsnerf
