#include "dds/entities.h"

#include <array>
#include <cstdlib>
#include <memory>
#include <utility>

namespace tra::station::dds {
namespace {

std::string failure(const std::string& what, dds_return_t code) {
  return "DDS: " + what + ": " + dds_strretcode(code);
}

// A QoS object for one call, deleted after it.
struct QosDeleter {
  void operator()(dds_qos_t* qos) const { dds_delete_qos(qos); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

QosPtr make_qos(const Qos& spec) {
  QosPtr qos(dds_create_qos());
  dds_qset_reliability(qos.get(),
                       spec.reliability == Reliability::kReliable ? DDS_RELIABILITY_RELIABLE
                                                                  : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(100));
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, spec.depth);
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  return qos;
}

}  // namespace

std::string domain_config(const DomainOptions& options) {
  if (options.interface.empty()) return "";
  const std::string interfaces =
      "<Interfaces><NetworkInterface name=\"" + options.interface + "\"/></Interfaces>";
  if (options.interface != "lo") {
    return "<CycloneDDS><Domain id=\"any\"><General>" + interfaces + "</General></Domain></CycloneDDS>";
  }
  // loopback carries no multicast: every participant takes a port of its own and finds the
  // others by unicast to the ports of the first indices on 127.0.0.1
  return "<CycloneDDS><Domain id=\"any\"><General>" + interfaces +
         "<AllowMulticast>false</AllowMulticast></General><Discovery>"
         "<ParticipantIndex>auto</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>"
         "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>";
}

Entity::Entity(dds_entity_t handle, const std::string& what) : handle_(handle) {
  if (handle < 0) {
    handle_ = 0;
    throw DdsError(failure(what, handle));
  }
}

Entity::Entity(Entity&& other) noexcept : handle_(std::exchange(other.handle_, 0)) {}

Entity& Entity::operator=(Entity&& other) noexcept {
  if (this != &other) {
    if (handle_ > 0) dds_delete(handle_);
    handle_ = std::exchange(other.handle_, 0);
  }
  return *this;
}

Entity::~Entity() {
  if (handle_ > 0) dds_delete(handle_);
}

Participant::Participant(const DomainOptions& options) : options_(options) {
  if (options.domain < 0 || options.domain > 232) {
    throw DdsError("DDS: domain " + std::to_string(options.domain) + " is outside 0 .. 232");
  }
  const auto domain = static_cast<dds_domainid_t>(options.domain);
  const char* environment = std::getenv("CYCLONEDDS_URI");
  const std::string config = domain_config(options);
  if ((environment == nullptr || *environment == '\0') && !config.empty()) {
    const dds_entity_t created = dds_create_domain(domain, config.c_str());
    // another participant of this process made the domain already, with the same settings
    if (created != DDS_RETCODE_PRECONDITION_NOT_MET) {
      domain_ = Entity(created, "cannot set up domain " + std::to_string(options.domain) +
                                    " on interface '" + options.interface + "'");
    }
  }
  participant_ = Entity(dds_create_participant(domain, nullptr, nullptr),
                        "cannot join domain " + std::to_string(options.domain));
}

namespace detail {

Entity create_topic(const Participant& participant, const dds_topic_descriptor_t* type,
                    const std::string& name) {
  return Entity(dds_create_topic(participant.get(), type, name.c_str(), nullptr, nullptr),
                "cannot create topic '" + name + "' of type " + type->m_typename);
}

Entity create_writer(const Participant& participant, const Entity& topic, const Qos& qos,
                     const std::string& name) {
  const QosPtr q = make_qos(qos);
  return Entity(dds_create_writer(participant.get(), topic.get(), q.get(), nullptr),
                "cannot create a writer of '" + name + "'");
}

Entity create_reader(const Participant& participant, const Entity& topic, const Qos& qos,
                     const std::string& name) {
  const QosPtr q = make_qos(qos);
  return Entity(dds_create_reader(participant.get(), topic.get(), q.get(), nullptr),
                "cannot create a reader of '" + name + "'");
}

void write(const Entity& writer, const void* sample, const std::string& name) {
  const dds_return_t status = dds_write(writer.get(), sample);
  if (status < 0) throw DdsError(failure("cannot write to '" + name + "'", status));
}

int take(const Entity& reader, const std::function<void(const void*)>& on_sample) {
  constexpr int kBatch = 16;
  int handed = 0;
  for (;;) {
    std::array<void*, kBatch> samples{};  // null: Cyclone lends its own buffers
    std::array<dds_sample_info_t, kBatch> infos{};
    const dds_return_t n = dds_take(reader.get(), samples.data(), infos.data(), kBatch, kBatch);
    if (n < 0) throw DdsError(failure("cannot take from a reader", n));
    if (n == 0) return handed;
    // the loan goes back whatever on_sample does
    struct Loan {
      dds_entity_t reader;
      std::array<void*, kBatch>& samples;
      int count;
      ~Loan() { dds_return_loan(reader, samples.data(), count); }
    } loan{reader.get(), samples, n};
    for (int i = 0; i < n; ++i) {
      if (!infos[i].valid_data) continue;
      on_sample(samples[i]);
      ++handed;
    }
    if (n < kBatch) return handed;
  }
}

int publications_matched(const Entity& writer) {
  dds_publication_matched_status_t status{};
  if (dds_get_publication_matched_status(writer.get(), &status) < 0) return 0;
  return static_cast<int>(status.current_count);
}

int subscriptions_matched(const Entity& reader) {
  dds_subscription_matched_status_t status{};
  if (dds_get_subscription_matched_status(reader.get(), &status) < 0) return 0;
  return static_cast<int>(status.current_count);
}

}  // namespace detail
}  // namespace tra::station::dds
