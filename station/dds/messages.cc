#include "dds/messages.h"

#include <cmath>
#include <stdexcept>

namespace tra::station::dds {
namespace {

using nlohmann::json;

std::string text(const char* s) { return s ? std::string(s) : std::string(); }

json header_json(const std_msgs_msg_dds__Header_& h) {
  return {{"stamp", {{"sec", h.stamp.sec}, {"nanosec", h.stamp.nanosec}}}, {"frame_id", text(h.frame_id)}};
}

template <class Sequence>
json numbers(const Sequence& s) {
  json out = json::array();
  for (std::uint32_t i = 0; i < s._length; ++i) out.push_back(s._buffer[i]);
  return out;
}

json vector3_json(const geometry_msgs_msg_dds__Vector3_& v) { return {{"x", v.x}, {"y", v.y}, {"z", v.z}}; }

double number_at(const json& j, const std::string& parent, const char* key) {
  const json* node = parent.empty() ? &j : nullptr;
  if (!parent.empty()) {
    const auto it = j.find(parent);
    if (it == j.end()) return 0.0;
    if (!it->is_object()) throw std::invalid_argument("'" + parent + "' must be an object");
    node = &*it;
  }
  const auto it = node->find(key);
  if (it == node->end()) return 0.0;
  const std::string where = parent.empty() ? key : parent + "." + key;
  if (!it->is_number() || !std::isfinite(it->get<double>())) {
    throw std::invalid_argument("'" + where + "' must be a finite number");
  }
  return it->get<double>();
}

}  // namespace

const std::vector<TopicInfo>& station_topics() {
  static const std::vector<TopicInfo> topics = {
      {kJointStatesTopic, MessageKind::kJointState, "sensor_msgs::msg::dds_::JointState_", true},
      {kEePoseTopic, MessageKind::kPoseStamped, "geometry_msgs::msg::dds_::PoseStamped_", true},
      {kOverShoulderImageTopic, MessageKind::kImage, "sensor_msgs::msg::dds_::Image_", true},
      {kWristImageTopic, MessageKind::kImage, "sensor_msgs::msg::dds_::Image_", true},
      {kEpisodeEventsTopic, MessageKind::kEpisodeEvent, "tra_station::msg::dds_::EpisodeEvent_", true},
      {kCmdVelTopic, MessageKind::kTwist, "geometry_msgs::msg::dds_::Twist_", false},
      {kGripperCommandTopic, MessageKind::kFloat64, "std_msgs::msg::dds_::Float64_", false},
  };
  return topics;
}

const TopicInfo& find_topic(const std::string& name) {
  const std::string full = name.rfind("rt/", 0) == 0 ? name : "rt/" + (name.rfind('/', 0) == 0 ? name.substr(1) : name);
  std::string known;
  for (const TopicInfo& t : station_topics()) {
    if (t.name == full) return t;
    known += (known.empty() ? "" : ", ") + t.name;
  }
  throw std::invalid_argument("no station topic '" + name + "' (topics: " + known + ")");
}

Time stamp_now() {
  const auto since_epoch = std::chrono::system_clock::now().time_since_epoch();
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(since_epoch).count();
  return {static_cast<std::int32_t>(ns / 1'000'000'000), static_cast<std::uint32_t>(ns % 1'000'000'000)};
}

json to_json(const JointState& m) {
  json names = json::array();
  for (std::uint32_t i = 0; i < m.name._length; ++i) names.push_back(text(m.name._buffer[i]));
  return {{"header", header_json(m.header)}, {"name", names}, {"position", numbers(m.position)},
          {"velocity", numbers(m.velocity)}, {"effort", numbers(m.effort)}};
}

json to_json(const PoseStamped& m) {
  const auto& p = m.pose.position;
  const auto& q = m.pose.orientation;
  return {{"header", header_json(m.header)},
          {"pose", {{"position", {{"x", p.x}, {"y", p.y}, {"z", p.z}}},
                    {"orientation", {{"x", q.x}, {"y", q.y}, {"z", q.z}, {"w", q.w}}}}}};
}

json to_json(const Image& m) {
  double sum = 0.0;
  for (std::uint32_t i = 0; i < m.data._length; ++i) sum += m.data._buffer[i];
  return {{"header", header_json(m.header)}, {"height", m.height}, {"width", m.width},
          {"encoding", text(m.encoding)}, {"is_bigendian", m.is_bigendian}, {"step", m.step},
          {"data_bytes", m.data._length},
          {"data_mean", m.data._length ? sum / m.data._length : 0.0}};
}

json to_json(const EpisodeEvent& m) {
  return {{"header", header_json(m.header)}, {"type", text(m.type)}, {"episode_id", text(m.episode_id)},
          {"task", text(m.task)}, {"driver", text(m.driver)}, {"reason", text(m.reason)},
          {"success", m.success}, {"partial", m.partial}, {"json", text(m.json)}};
}

json to_json(const Twist& m) { return {{"linear", vector3_json(m.linear)}, {"angular", vector3_json(m.angular)}}; }

json to_json(const Float64& m) { return {{"data", m.data}}; }

Twist twist_from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("a Twist must be a JSON object {\"linear\": ..., \"angular\": ...}");
  Twist t{};
  t.linear = {number_at(j, "linear", "x"), number_at(j, "linear", "y"), number_at(j, "linear", "z")};
  t.angular = {number_at(j, "angular", "x"), number_at(j, "angular", "y"), number_at(j, "angular", "z")};
  return t;
}

Float64 float64_from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("a Float64 must be a JSON object {\"data\": x}");
  if (!j.contains("data")) throw std::invalid_argument("'data' is required");
  return Float64{number_at(j, "", "data")};
}

}  // namespace tra::station::dds
