#pragma once

// Small RAII wrappers over Cyclone DDS's C API (the only binding Debian ships): a participant on
// a domain configured for loopback or one interface, and typed writers and readers of the C
// structs idlc generates from station/dds/idl.

#include <functional>
#include <stdexcept>
#include <string>

#include <dds/dds.h>

namespace tra::station::dds {

/// A DDS call that failed, naming the call and Cyclone's reason.
class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Where a participant talks.
struct DomainOptions {
  int domain = 0;
  /// "lo" (the default): loopback only, discovery by unicast to 127.0.0.1 since loopback has no
  /// multicast. Another name: that interface, with multicast discovery. Empty: Cyclone's own
  /// choice. When the environment sets CYCLONEDDS_URI, that configuration is used as it is.
  std::string interface = "lo";
};

/// Cyclone's XML configuration for `options` (empty for an empty interface).
std::string domain_config(const DomainOptions& options);

/// Owns one DDS entity and deletes it (and its children) when destroyed. Move-only.
class Entity {
 public:
  Entity() = default;
  /// Takes `handle`; a negative one (a failed create call) throws DdsError naming `what`.
  Entity(dds_entity_t handle, const std::string& what);
  Entity(Entity&& other) noexcept;
  Entity& operator=(Entity&& other) noexcept;
  Entity(const Entity&) = delete;
  Entity& operator=(const Entity&) = delete;
  ~Entity();
  dds_entity_t get() const { return handle_; }

 private:
  dds_entity_t handle_ = 0;
};

/// A domain participant. Throws DdsError when the domain cannot be created (a configuration
/// Cyclone rejects, an interface that does not exist).
class Participant {
 public:
  explicit Participant(const DomainOptions& options = {});
  dds_entity_t get() const { return participant_.get(); }
  const DomainOptions& options() const { return options_; }

 private:
  DomainOptions options_;
  Entity domain_;  // owned when this participant created the domain in this process
  Entity participant_;
};

enum class Reliability { kReliable, kBestEffort };

/// The QoS of a writer or reader: volatile durability, keep-last history of `depth`.
struct Qos {
  Reliability reliability = Reliability::kReliable;
  int depth = 10;
};

/// The idlc descriptor of a generated C type; specialised for each in messages.h.
template <class T>
struct TypeOf;

namespace detail {
Entity create_topic(const Participant& participant, const dds_topic_descriptor_t* type,
                    const std::string& name);
Entity create_writer(const Participant& participant, const Entity& topic, const Qos& qos,
                     const std::string& name);
Entity create_reader(const Participant& participant, const Entity& topic, const Qos& qos,
                     const std::string& name);
void write(const Entity& writer, const void* sample, const std::string& name);
int take(const Entity& reader, const std::function<void(const void*)>& on_sample);
int publications_matched(const Entity& writer);
int subscriptions_matched(const Entity& reader);
}  // namespace detail

/// Writes samples of T on one topic.
template <class T>
class Writer {
 public:
  Writer(const Participant& participant, const std::string& topic, Qos qos = {})
      : name_(topic),
        topic_(detail::create_topic(participant, TypeOf<T>::descriptor(), topic)),
        writer_(detail::create_writer(participant, topic_, qos, topic)) {}
  /// Publishes one sample; throws DdsError when Cyclone refuses it.
  void write(const T& sample) { detail::write(writer_, &sample, name_); }
  /// Readers matched now.
  int matched() const { return detail::publications_matched(writer_); }
  const std::string& topic() const { return name_; }

 private:
  std::string name_;
  Entity topic_;
  Entity writer_;
};

/// Takes samples of T from one topic.
template <class T>
class Reader {
 public:
  Reader(const Participant& participant, const std::string& topic, Qos qos = {})
      : name_(topic),
        topic_(detail::create_topic(participant, TypeOf<T>::descriptor(), topic)),
        reader_(detail::create_reader(participant, topic_, qos, topic)) {}
  /// Takes every sample waiting, calling `on_sample` for each one with data (not for
  /// disposals); returns how many it handed over. The sample is valid only during the call.
  int take(const std::function<void(const T&)>& on_sample) {
    return detail::take(reader_, [&](const void* sample) { on_sample(*static_cast<const T*>(sample)); });
  }
  /// Writers matched now.
  int matched() const { return detail::subscriptions_matched(reader_); }
  const std::string& topic() const { return name_; }

 private:
  std::string name_;
  Entity topic_;
  Entity reader_;
};

}  // namespace tra::station::dds
