// `station bench --policy` in a tiny configuration: both sides train the same network, and a
// reference that does not is reported as a mismatch.

#include "bench/bench_policy.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace tra::station {
namespace {

namespace fs = std::filesystem;

// one timed step of a batch of 8 per round, so that the test measures nothing but runs it all
PolicyBenchOptions tiny() {
  PolicyBenchOptions o;
  o.batch = 8;
  o.threads = 1;
  o.rounds = 1;
  o.warmup_steps = 1;
  o.steps = 1;
  o.inference_steps = 0;
  o.reference = default_policy_reference();
  return o;
}

TEST(BenchPolicy, BothSidesTrainTheSameNetworkOnTheSameBatchAndReportTheirRates) {
  PolicyBenchOptions o = tiny();
  o.inference_steps = 2;
  const nlohmann::json report = bench_policy(o);
  for (const char* mode : {"state", "pixels"}) {
    SCOPED_TRACE(mode);
    const nlohmann::json& t = report.at("training").at(mode);
    EXPECT_GT(t.at("cpp").at("samples_per_s").get<double>(), 0.0);
    ASSERT_TRUE(t.at("python").is_object()) << "the reference side: " << t.at("python").dump();
    EXPECT_GT(t.at("python").at("samples_per_s").get<double>(), 0.0);
    EXPECT_GT(t.at("cpp").at("parameters").get<long long>(), 0);
    EXPECT_EQ(t.at("cpp").at("parameters"), t.at("python").at("parameters"));
    EXPECT_TRUE(t.at("parameters_match").get<bool>());
    EXPECT_TRUE(t.at("loss_check").at("match").get<bool>()) << t.at("loss_check").dump();
    EXPECT_GT(t.at("ratio_cpp_over_python").get<double>(), 0.0);
    const nlohmann::json& i = report.at("inference").at(mode).at("threads_1");
    EXPECT_GT(i.at("act_ms").at("median").get<double>(), 0.0);
    EXPECT_GT(i.at("network_ms").at("median").get<double>(), 0.0);
  }
  EXPECT_EQ(report.at("training").at("state").at("observation_size").get<int>() > 7, true);
  EXPECT_EQ(report.at("training").at("pixels").at("observation_size").get<int>(), 7);
  EXPECT_GT(report.at("inference")
                .at("pixels")
                .at("threads_1")
                .at("render_ms")
                .at("median")
                .get<double>(),
            0.0);
  EXPECT_TRUE(report.at("problems").empty()) << report.at("problems").dump();
}

// the shipped pixels checkpoint's size: its trunk halves the frame first, on both sides
TEST(BenchPolicy, TheTrunkForFramesOver64PixelsIsTheSameNetworkInTheReference) {
  PolicyBenchOptions o = tiny();
  o.image_size = 128;
  const nlohmann::json report = bench_policy(o);
  const nlohmann::json& t = report.at("training").at("pixels");
  EXPECT_EQ(t.at("image_size").get<int>(), 128);
  ASSERT_TRUE(t.at("python").is_object()) << "the reference side: " << t.at("python").dump();
  EXPECT_TRUE(t.at("parameters_match").get<bool>());
  EXPECT_TRUE(t.at("loss_check").at("match").get<bool>()) << t.at("loss_check").dump();
  EXPECT_NE(t.at("cpp").at("parameters"),
            bench_policy(tiny()).at("training").at("pixels").at("cpp").at("parameters"));
  EXPECT_TRUE(report.at("problems").empty()) << report.at("problems").dump();
}

TEST(BenchPolicy, AReferenceOfAnotherNetworkIsReportedAsAMismatch) {
  // a stand-in reference that "trains" a network of one tensor of 5 values and gets another loss
  const fs::path script =
      fs::temp_directory_path() / ("tra-fake-reference-" + std::to_string(getpid()) + ".sh");
  std::ofstream(script) << "echo '{\"samples_per_s\": 1.0, \"step_ms\": [1.0], \"parameters\": 5,"
                           " \"parameter_shapes\": {\"phi.net.0.weight\": [5]},"
                           " \"loss_check\": {\"total\": -1.0}}'\n";
  PolicyBenchOptions o = tiny();
  o.python = "/bin/sh";
  o.reference = script;
  const nlohmann::json report = bench_policy(o);
  fs::remove(script);
  const nlohmann::json& t = report.at("training").at("state");
  EXPECT_FALSE(t.at("parameters_match").get<bool>());
  EXPECT_FALSE(t.at("parameter_mismatches").empty());
  EXPECT_FALSE(t.at("loss_check").at("match").get<bool>());
  const std::string problems = report.at("problems").dump();
  EXPECT_NE(problems.find("state: PARAMETER MISMATCH"), std::string::npos) << problems;
  EXPECT_NE(problems.find("pixels: LOSS MISMATCH"), std::string::npos) << problems;
}

TEST(BenchPolicy, WithoutAnInterpreterThePythonSideIsUnavailableAndTheCppSideStillReported) {
  PolicyBenchOptions o = tiny();
  o.python = "/nonexistent/python3";
  const nlohmann::json report = bench_policy(o);
  for (const char* mode : {"state", "pixels"}) {
    const nlohmann::json& t = report.at("training").at(mode);
    EXPECT_GT(t.at("cpp").at("samples_per_s").get<double>(), 0.0) << mode;
    EXPECT_EQ(t.at("python").get<std::string>().rfind(
                  "unavailable: no interpreter '/nonexistent/python3'", 0),
              0u)
        << t.at("python").dump();
    EXPECT_TRUE(t.at("ratio_cpp_over_python").is_null());
  }
}

TEST(BenchPolicy, AReferenceScriptThatIsMissingIsNamed) {
  PolicyBenchOptions o = tiny();
  o.reference = "/nonexistent/reference_train.py";
  const nlohmann::json report = bench_policy(o);
  EXPECT_EQ(report.at("training").at("state").at("python").get<std::string>(),
            "unavailable: reference script '/nonexistent/reference_train.py': no such file");
}

}  // namespace
}  // namespace tra::station
