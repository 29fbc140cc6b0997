// Whole-file text read/write for tests that build or break scene files by hand.
#pragma once
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace mmism::test {

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline void write_text(const std::filesystem::path& p, const std::string& s) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << s;
}

}  // namespace mmism::test
