// `mmism info` (tools/cli/cmd_info.cpp): exit 0 with the summary on stdout for a good file,
// exit 2 with the reader's message on stderr for a bad one.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include "tests/weights/weights_builder.h"
#include "tools/cli/commands.h"

namespace mmism {
namespace {

TEST(CmdInfo, ExitCodesAndStreams) {
  auto dir = std::filesystem::temp_directory_path() / ("mmism_info_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::vector<uint8_t>& b) {
    std::string path = (dir / name).string();
    std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(b.data()), b.size());
    return path;
  };
  const std::string good = write("good.safetensors", test::base_parts().bytes());
  std::ostringstream out, err;
  EXPECT_EQ(cli::cmd_info(good, out, err), cli::kOk);
  EXPECT_NE(out.str().find("checksum:"), std::string::npos);
  EXPECT_NE(out.str().find("tasks:      depth"), std::string::npos);
  EXPECT_TRUE(err.str().empty()) << err.str();

  auto parts = test::base_parts();
  parts.data.pop_back();
  const std::string cut = write("cut.safetensors", parts.bytes());
  std::ostringstream out2, err2;
  EXPECT_EQ(cli::cmd_info(cut, out2, err2), cli::kUsage);
  EXPECT_TRUE(out2.str().empty());
  EXPECT_NE(err2.str().find(cut), std::string::npos) << err2.str();
  EXPECT_NE(err2.str().find("'conv.weight'"), std::string::npos) << err2.str();

  auto badcfg = test::base_parts();
  badcfg.metadata = test::metadata_json("mmism", "1", R"({"tasks":"depth"})");
  const std::string bc = write("badcfg.safetensors", badcfg.bytes());
  std::ostringstream out3, err3;
  EXPECT_EQ(cli::cmd_info(bc, out3, err3), cli::kUsage);
  EXPECT_NE(err3.str().find("config key 'tasks'"), std::string::npos) << err3.str();

  std::ostringstream out4, err4;
  EXPECT_EQ(cli::cmd_info((dir / "absent.safetensors").string(), out4, err4), cli::kUsage);
  EXPECT_NE(err4.str().find("absent.safetensors"), std::string::npos) << err4.str();
  std::filesystem::remove_all(dir);
}

}  // namespace
// Weights made by `export.py --random` carry "random_init": "true"; `mmism info` says so.
TEST(CmdInfo, ShowsRandomInit) {
  auto dir = std::filesystem::temp_directory_path() / ("mmism_info_random_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  auto parts = test::base_parts();
  auto meta = nlohmann::json::parse(parts.metadata);
  const std::string trained_path = (dir / "trained.safetensors").string();
  const auto trained = parts.bytes();
  std::ofstream(trained_path, std::ios::binary).write(reinterpret_cast<const char*>(trained.data()), trained.size());
  meta["random_init"] = "true";
  parts.metadata = meta.dump();
  const std::string random_path = (dir / "random.safetensors").string();
  const auto random = parts.bytes();
  std::ofstream(random_path, std::ios::binary).write(reinterpret_cast<const char*>(random.data()), random.size());
  std::ostringstream out, err, out2;
  EXPECT_EQ(cli::cmd_info(random_path, out, err), cli::kOk) << err.str();
  EXPECT_NE(out.str().find("RANDOM"), std::string::npos) << out.str();
  EXPECT_EQ(cli::cmd_info(trained_path, out2, err), cli::kOk) << err.str();
  EXPECT_EQ(out2.str().find("RANDOM"), std::string::npos) << out2.str();
  std::filesystem::remove_all(dir);
}

}  // namespace mmism
