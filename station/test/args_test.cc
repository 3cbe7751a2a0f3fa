// The command-line parser every subcommand shares.

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "base/args.h"
#include "base/station_process.h"

namespace tra::station {
namespace {

// Args reads argv as main() gets it; keeps the strings alive for the parser
class Argv {
 public:
  explicit Argv(std::vector<std::string> words) : words_(std::move(words)) {
    for (std::string& w : words_) pointers_.push_back(w.data());
  }
  int argc() const { return static_cast<int>(pointers_.size()); }
  char** argv() { return pointers_.data(); }

 private:
  std::vector<std::string> words_;
  std::vector<char*> pointers_;
};

Args parse(std::vector<std::string> words) {
  Argv argv(std::move(words));
  return Args(argv.argc(), argv.argv(), 2, {"policy", "port", "scene"}, {"verbose"});
}

TEST(ArgsTest, RepeatedFlagKeepsEveryValueInOrder) {
  const Args args = parse({"station", "serve", "--policy", "a.pt", "--scene", "drawer",
                           "--policy=b.pt", "--policy", "c.pt"});
  EXPECT_EQ(args.texts("policy"), (std::vector<std::string>{"a.pt", "b.pt", "c.pt"}));
  EXPECT_EQ(args.texts("scene"), (std::vector<std::string>{"drawer"}));
  EXPECT_TRUE(args.texts("port").empty());
  // the single-value accessors still read the last value
  EXPECT_EQ(args.text("policy"), "c.pt");
}

TEST(ArgsTest, SingleValueFlagsBehaveAsBefore) {
  const Args args = parse({"station", "serve", "--port", "8080", "--port", "9090", "--verbose"});
  EXPECT_EQ(args.integer("port"), 9090);
  EXPECT_TRUE(args.on("verbose"));
  EXPECT_FALSE(args.has("policy"));
  EXPECT_EQ(args.text("scene", "empty"), "empty");
  EXPECT_THROW(args.text("scene"), std::invalid_argument);
}

TEST(ArgsTest, ProblemsNameTheFlag) {
  try {
    parse({"station", "serve", "--policy"});
    FAIL() << "a flag without its value was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("--policy needs a value"), std::string::npos) << e.what();
  }
  try {
    parse({"station", "serve", "--policies", "a.pt"});
    FAIL() << "an unknown flag was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("unknown flag --policies"), std::string::npos) << e.what();
  }
}

// `station COMMAND --help` prints what the command takes instead of refusing --help as a flag
TEST(CommandLine, HelpAfterACommandPrintsItsFlags) {
  const std::string station = STATION_BINARY;
  const auto [status, output] = run_command(station + " policy-eval --policy x.pt --help");
  EXPECT_EQ(status, 0) << output;
  EXPECT_NE(output.find("usage: station policy-eval: "), std::string::npos) << output;
  EXPECT_NE(output.find("--expert-stages K"), std::string::npos) << output;
  const auto [unknown_status, unknown_output] = run_command(station + " fly --help");
  EXPECT_EQ(unknown_status, 2);
  EXPECT_NE(unknown_output.find("unknown command 'fly'"), std::string::npos) << unknown_output;
}

}  // namespace
}  // namespace tra::station
