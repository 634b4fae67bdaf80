// Component configuration: a YAML file sets options by their long names, the command line
// overrides it, and a malformed file is an error naming the line.
#include <gtest/gtest.h>

#include <fstream>

#include "ecompass/component/common_options.hpp"
#include "ecompass/component/yaml_config.hpp"

namespace {

std::string write(const std::string& name, const std::string& text) {
  const std::string path = std::string(::testing::TempDir()) + name;
  std::ofstream(path) << text;
  return path;
}

struct Parsed {
  ecompass::component::CommonOptions common;
  std::string state;
  std::vector<double> position;
};

void parse(Parsed& p, std::vector<std::string> args) {
  CLI::App app{"test"};
  ecompass::component::add_common_options(app, p.common);
  app.add_option("--state", p.state);
  app.add_option("--position", p.position)->expected(3);
  std::vector<const char*> argv{"test"};
  for (auto& a : args) argv.push_back(a.c_str());
  app.parse(static_cast<int>(argv.size()), argv.data());
}

TEST(YamlConfig, FileSetsOptionsByLongName) {
  const auto cfg = write("c1.yaml",
                         "sensor-id: front\ndomain: 7\nloopback: true\nstate: /tmp/x.json\n"
                         "position: [52.5, 13.4, 34]\nlog-level: debug\n");
  Parsed p;
  parse(p, {"--config", cfg});
  EXPECT_EQ(p.common.sensor_id, "front");
  EXPECT_EQ(p.common.domain, 7);
  EXPECT_TRUE(p.common.loopback);
  EXPECT_EQ(p.state, "/tmp/x.json");
  ASSERT_EQ(p.position.size(), 3u);
  EXPECT_DOUBLE_EQ(p.position[1], 13.4);
  EXPECT_EQ(p.common.log_level, "debug");
}

TEST(YamlConfig, CommandLineOverridesTheFile) {
  const auto cfg = write("c2.yaml", "sensor-id: front\ndomain: 7\n");
  Parsed p;
  parse(p, {"--config", cfg, "--domain", "9"});
  EXPECT_EQ(p.common.domain, 9);
  EXPECT_EQ(p.common.sensor_id, "front");
}

TEST(YamlConfig, MalformedFileNamesTheLine) {
  const auto cfg = write("c3.yaml", "sensor-id: front\ndomain: [7\n");
  Parsed p;
  try {
    parse(p, {"--config", cfg});
    FAIL() << "a malformed YAML file must be refused";
  } catch (const CLI::Error& e) {
    EXPECT_NE(std::string(e.what()).find("line"), std::string::npos) << e.what();
  }
}

TEST(YamlConfig, ValuesAreCheckedLikeFlags) {
  const auto cfg = write("c4.yaml", "domain: 999\n");
  Parsed p;
  EXPECT_THROW(parse(p, {"--config", cfg}), CLI::ValidationError);
}

}  // namespace
