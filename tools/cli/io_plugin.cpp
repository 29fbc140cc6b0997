// The plugin side of io_commands.h: the table of the I/O subcommands, built into mmism-io.so
// with the OpenCV / PCL readers and writers they use.
#include "tools/cli/io_commands.h"

extern "C" __attribute__((visibility("default"))) const mmism::cli::IoCommands* mmism_cli_io_commands() {
  static const mmism::cli::IoCommands table{mmism::cli::kIoCommandsVersion, &mmism::cli::cmd_run,
                                            &mmism::cli::cmd_eval, &mmism::cli::cmd_synth,
                                            &mmism::cli::cmd_dump};
  return &table;
}
