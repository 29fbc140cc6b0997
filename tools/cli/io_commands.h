// The subcommands that read or write images and point clouds (run, eval, synth, dump) live in a
// plugin, `mmism-io.so`, loaded only when one of them runs. Why: Debian's OpenCV imgcodecs and
// PCL io pull in ~190 shared libraries (GDAL, VTK, poppler, ...). Mapping and relocating them
// costs ~70 MB of resident memory and ~0.1 s at every start, which `mmism bench`, `info` and
// `verify` (and every short batch job) would otherwise pay for nothing.
#pragma once
#include <ostream>
#include <string>

#include "tools/cli/commands.h"

namespace mmism::cli {

// The plugin's entry points; a new field goes at the end, with a new kIoCommandsVersion.
struct IoCommands {
  int version;
  int (*run)(const RunOptions&, std::ostream&, std::ostream&);
  int (*eval)(const std::string&, const std::string&, const std::string&, const std::string&,
              std::ostream&, std::ostream&);
  int (*synth)(const std::string&, const io::SynthOptions&, std::ostream&, std::ostream&);
  int (*dump)(const DumpOptions&, std::ostream&, std::ostream&);
};
constexpr int kIoCommandsVersion = 1;
constexpr const char* kIoPluginName = "mmism-io.so";
// The C symbol the plugin exports (io_plugin.cpp).
constexpr const char* kIoPluginSymbol = "mmism_cli_io_commands";

// Loads the plugin once: beside the executable (the build tree), else in MMISM_IO_PLUGIN_RELDIR
// relative to it (the install tree, e.g. ../lib/mmism). Null, with `why` naming every path
// tried and the loader's message, when it cannot.
const IoCommands* load_io_commands(std::string& why);

}  // namespace mmism::cli
