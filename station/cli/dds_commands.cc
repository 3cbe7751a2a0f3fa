// `station dds-echo TOPIC` and `station dds-send TOPIC JSON`: a station's DDS topics from the
// command line, as separate processes (what the DDS test drives the station with).

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <stdexcept>
#include <thread>

#include <nlohmann/json.hpp>

#include "base/args.h"
#include "cli/commands.h"
#include "dds/flags.h"
#include "dds/messages.h"

namespace tra::station {
namespace {

using Clock = std::chrono::steady_clock;

std::atomic<bool> interrupted{false};

void on_signal(int) { interrupted = true; }

long long wall_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string topic_argument(int argc, char** argv, const char* rest) {
  if (argc < 3 || std::string(argv[2]).rfind("--", 0) == 0) {
    throw std::invalid_argument(std::string("needs a TOPIC") + rest);
  }
  return argv[2];
}

// Prints each sample of T on `topic` as a JSON line until `count` arrived (0: until killed) or
// `timeout` passed; returns how many arrived.
template <class T>
long long echo(const dds::Participant& participant, const std::string& topic, long long count,
               Clock::time_point deadline) {
  dds::Reader<T> reader(participant, topic, {dds::Reliability::kBestEffort, 50});
  long long received = 0;
  while (!interrupted && (count == 0 || received < count) && Clock::now() < deadline) {
    reader.take([&](const T& sample) {
      if (count != 0 && received >= count) return;
      const nlohmann::json line = {{"topic", topic}, {"received_ms", wall_ms()}, {"sample", dds::to_json(sample)}};
      std::printf("%s\n", line.dump().c_str());
      ++received;
    });
    std::fflush(stdout);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return received;
}

template <class T>
long long send(const dds::Participant& participant, const std::string& topic, const T& sample,
               long long count, double rate_hz, Clock::duration wait) {
  dds::Writer<T> writer(participant, topic);
  const auto wait_until = Clock::now() + wait;
  while (writer.matched() == 0 && Clock::now() < wait_until && !interrupted) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (writer.matched() == 0) {
    throw std::runtime_error("no reader of " + topic + " appeared (is `station serve --dds` running on this domain?)");
  }
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1.0 / rate_hz));
  auto next = Clock::now();
  long long sent = 0;
  while (!interrupted && (count == 0 || sent < count)) {
    writer.write(sample);
    ++sent;
    next += period;
    std::this_thread::sleep_until(next);
  }
  return sent;
}

}  // namespace

dds::DomainOptions parse_dds_domain_flags(const Args& args) {
  dds::DomainOptions options;
  options.domain = static_cast<int>(args.integer("dds-domain", 0, 0, 232));
  const std::string interface = args.text("dds-interface", "lo");
  // it goes into Cyclone's XML configuration: a name, nothing more
  if (!is_safe_name(interface)) {
    throw std::invalid_argument("--dds-interface: expected an interface name (lo, eth0, ...) or 'any', got '" +
                                interface + "'");
  }
  options.interface = interface == "any" ? "" : interface;
  return options;
}

int run_dds_echo(int argc, char** argv) {
  const std::string name = topic_argument(argc, argv, " (station dds-echo rt/joint_states)");
  Args args(argc, argv, 3, {"dds-domain", "dds-interface", "count", "timeout"});
  const dds::TopicInfo& topic = dds::find_topic(name);
  const long long count = args.integer("count", 0, 0);
  const double timeout_s = args.has("timeout")
                               ? parse_real_flag("timeout", args.text("timeout"), 0.1, 1e6, "seconds in [0.1, 1000000]")
                               : 1e9;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(timeout_s));
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const dds::Participant participant(parse_dds_domain_flags(args));
  std::fprintf(stderr, "dds-echo: %s (%s) on domain %d\n", topic.name.c_str(), topic.type.c_str(),
               participant.options().domain);
  long long received = 0;
  switch (topic.kind) {
    case dds::MessageKind::kJointState: received = echo<dds::JointState>(participant, topic.name, count, deadline); break;
    case dds::MessageKind::kPoseStamped: received = echo<dds::PoseStamped>(participant, topic.name, count, deadline); break;
    case dds::MessageKind::kImage: received = echo<dds::Image>(participant, topic.name, count, deadline); break;
    case dds::MessageKind::kEpisodeEvent: received = echo<dds::EpisodeEvent>(participant, topic.name, count, deadline); break;
    case dds::MessageKind::kTwist: received = echo<dds::Twist>(participant, topic.name, count, deadline); break;
    case dds::MessageKind::kFloat64: received = echo<dds::Float64>(participant, topic.name, count, deadline); break;
  }
  if (count != 0 && received < count && !interrupted) {
    std::fprintf(stderr, "dds-echo: %lld of %lld samples of %s within %.1f s\n", received, count,
                 topic.name.c_str(), timeout_s);
    return 1;
  }
  return 0;
}

int run_dds_send(int argc, char** argv) {
  const std::string name = topic_argument(argc, argv, " and a JSON sample (station dds-send rt/cmd_vel '{\"linear\": {\"x\": 0.05}}')");
  if (argc < 4 || std::string(argv[3]).rfind("--", 0) == 0) {
    throw std::invalid_argument("needs a JSON sample after the topic");
  }
  Args args(argc, argv, 4, {"dds-domain", "dds-interface", "count", "rate", "wait"});
  const dds::TopicInfo& topic = dds::find_topic(name);
  if (topic.station_publishes) {
    throw std::invalid_argument("the station publishes " + topic.name + "; it reads " +
                                dds::kCmdVelTopic + " and " + dds::kGripperCommandTopic);
  }
  const nlohmann::json sample = nlohmann::json::parse(argv[3], nullptr, false);
  if (sample.is_discarded()) throw std::invalid_argument(std::string("the sample is not JSON: ") + argv[3]);
  const long long count = args.integer("count", 1, 0);
  const double rate = args.has("rate") ? parse_real_flag("rate", args.text("rate"), 0.01, 1000.0, "Hz in [0.01, 1000]") : 10.0;
  const double wait_s = args.has("wait") ? parse_real_flag("wait", args.text("wait"), 0.0, 3600.0, "seconds in [0, 3600]") : 5.0;
  const auto wait = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(wait_s));
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  const dds::Participant participant(parse_dds_domain_flags(args));
  long long sent = 0;
  try {
    if (topic.kind == dds::MessageKind::kTwist) {
      sent = send(participant, topic.name, dds::twist_from_json(sample), count, rate, wait);
    } else {
      sent = send(participant, topic.name, dds::float64_from_json(sample), count, rate, wait);
    }
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(topic.name + ": " + e.what());
  }
  std::fprintf(stderr, "dds-send: %lld samples to %s\n", sent, topic.name.c_str());
  return 0;
}

}  // namespace tra::station
