// The executable side of io_commands.h: finds and opens mmism-io.so.
#include <dlfcn.h>
#include <unistd.h>

#include <climits>
#include <string>
#include <vector>

#include "tools/cli/io_commands.h"

namespace mmism::cli {

namespace {
std::string executable_dir() {
  std::vector<char> buf(PATH_MAX + 1);
  const ssize_t n = ::readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  if (n <= 0) return ".";
  const std::string path(buf.data(), size_t(n));
  const size_t slash = path.rfind('/');
  return slash == std::string::npos ? "." : path.substr(0, slash);
}

struct Loaded {
  const IoCommands* table = nullptr;
  std::string failure;  // every path tried and why it failed; empty once loaded
};

Loaded open_plugin() {
  Loaded out;
  const std::string dir = executable_dir();
  std::vector<std::string> candidates = {dir + "/" + kIoPluginName};
#ifdef MMISM_IO_PLUGIN_RELDIR
  candidates.push_back(dir + "/" MMISM_IO_PLUGIN_RELDIR "/" + kIoPluginName);
#endif
  for (const std::string& path : candidates) {
    if (::access(path.c_str(), F_OK) != 0) {
      out.failure += "\n  " + path + ": not there";
      continue;
    }
    // RTLD_LOCAL: the plugin's own copy of the core stays out of the executable's namespace.
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
      out.failure += std::string("\n  ") + ::dlerror();  // names the file
      continue;
    }
    using Entry = const IoCommands* (*)();
    auto entry = reinterpret_cast<Entry>(::dlsym(handle, kIoPluginSymbol));
    const IoCommands* t = entry ? entry() : nullptr;
    if (!t || t->version != kIoCommandsVersion) {
      out.failure += "\n  " + path + ": not an mmism-io plugin of this version (rebuild or reinstall mmism)";
      continue;
    }
    return {t, ""};
  }
  return out;
}
}  // namespace

const IoCommands* load_io_commands(std::string& why) {
  static const Loaded loaded = open_plugin();  // once, thread-safe
  why = loaded.failure;
  return loaded.table;
}

}  // namespace mmism::cli
