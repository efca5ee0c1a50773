#pragma once
// Typed DDS publishers and subscribers over the generated tn_msgs types.
//
//   auto pub = Publisher<tn_msgs::Trajectory>::create(participant, topics::kTrajectory);
//   TN_RETURN_IF_ERROR(pub->publish(msg));
//
//   // take-latest (poll from your own loop):
//   auto sub = Subscriber<tn_msgs::Odometry>::create(participant, topics::kOdometry);
//   if (auto odom = sub->take_latest()) use(*odom);
//   // or a callback, run on a Fast DDS receive thread (keep it short, do not block):
//   SubscriberOptions<tn_msgs::Trajectory> o;
//   o.on_sample = [](const tn_msgs::Trajectory& t, const ReceiveInfo& info) { ... };
//   o.validator = [](const tn_msgs::Trajectory& t) { return validate_trajectory(t); };
//
// A sample the validator rejects is counted as invalid (SubscriberStats) and never delivered.
// QoS comes from the profile of the topic's class (topics.hpp); a topic that is not ours needs an
// explicit class. Fast DDS types stay out of this header (type-erased cores in src/).

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "tn/core/clock.hpp"
#include "tn/core/log.hpp"
#include "tn/core/status.hpp"
#include "tn/transport/msgs.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport {

/// Delivery details of one sample.
struct ReceiveInfo {
  TimeNs source_stamp_ns = 0;  ///< Writer's DDS source timestamp (its system clock) [ns].
  TimeNs receive_ns = 0;       ///< tn::SystemClock time when the sample was taken [ns].
};

struct SubscriberStats {
  std::uint64_t received = 0;  ///< Samples with data taken from DDS (valid + invalid).
  std::uint64_t invalid = 0;   ///< Rejected by the validator, not delivered.
  std::uint64_t lost = 0;      ///< Reported lost by DDS (best-effort gaps, overwritten history).
};

namespace detail {

using MakeType = eprosima::fastdds::dds::TopicDataType* (*)();

/// What a topic endpoint is: checked against kTopics (type name) and given its QoS class.
struct EndpointSpec {
  std::string topic;
  const char* type_name = nullptr;
  MakeType make_type = nullptr;
  std::optional<QosClass> qos;  ///< Unset: the class kTopics gives the topic.
};

class WriterCore {
 public:
  static Expected<std::unique_ptr<WriterCore>> create(const Participant& participant, const EndpointSpec& spec);
  ~WriterCore();
  WriterCore(const WriterCore&) = delete;
  WriterCore& operator=(const WriterCore&) = delete;

  Status write(const void* sample);
  int matched() const;
  bool wait_matched(int n, double timeout_s) const;
  Status wait_acknowledged(double timeout_s);
  const std::string& topic() const;
  QosClass qos() const;

  struct Impl;

 private:
  explicit WriterCore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class ReaderCore {
 public:
  /// Called on a DDS thread with the sample just taken into `scratch`.
  using OnSample = std::function<void(void* scratch, const ReceiveInfo& info)>;
  using OnLost = std::function<void(std::uint64_t count)>;

  static Expected<std::unique_ptr<ReaderCore>> create(const Participant& participant, const EndpointSpec& spec,
                                                      void* scratch, OnSample on_sample, OnLost on_lost);
  ~ReaderCore();  ///< Returns only when no callback runs any more.
  ReaderCore(const ReaderCore&) = delete;
  ReaderCore& operator=(const ReaderCore&) = delete;

  int matched() const;
  bool wait_matched(int n, double timeout_s) const;
  const std::string& topic() const;
  QosClass qos() const;

  struct Impl;

 private:
  explicit ReaderCore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

template <typename T>
EndpointSpec spec_for(std::string_view topic, std::optional<QosClass> qos) {
  return EndpointSpec{std::string(topic), MsgTraits<T>::kTypeName, &MsgTraits<T>::make_type, qos};
}

}  // namespace detail

template <typename T>
class Publisher {
 public:
  /// QoS class from kTopics; `topic` must be one of ours and carry T.
  static Expected<Publisher> create(const Participant& participant, std::string_view topic) {
    return make(participant, detail::spec_for<T>(topic, std::nullopt));
  }
  /// Explicit QoS class (any topic name; a known topic must still carry T).
  static Expected<Publisher> create(const Participant& participant, std::string_view topic, QosClass qos) {
    return make(participant, detail::spec_for<T>(topic, qos));
  }

  /// Writes one sample; an error names the topic.
  Status publish(const T& msg) { return core_->write(&msg); }
  /// Matched DDS readers (in any process).
  int matched_subscribers() const { return core_->matched(); }
  /// Waits until at least `n` readers matched; false on timeout.
  bool wait_for_subscribers(int n, double timeout_s) const { return core_->wait_matched(n, timeout_s); }
  /// Reliable topics: waits until every matched reader acknowledged every sample (call before
  /// exiting a short-lived sender). Best-effort topics return OK at once.
  Status wait_for_acknowledgments(double timeout_s) { return core_->wait_acknowledged(timeout_s); }
  const std::string& topic() const { return core_->topic(); }

 private:
  static Expected<Publisher> make(const Participant& participant, const detail::EndpointSpec& spec) {
    auto core = detail::WriterCore::create(participant, spec);
    if (!core) return core.status();
    return Publisher(std::move(*core));
  }
  explicit Publisher(std::unique_ptr<detail::WriterCore> core) : core_(std::move(core)) {}
  std::unique_ptr<detail::WriterCore> core_;
};

template <typename T>
struct SubscriberOptions {
  /// Unset: the topic's class from kTopics.
  std::optional<QosClass> qos;
  /// Set: every valid sample is delivered to it on a DDS receive thread and take_latest() stays
  /// empty. Unset: take-latest mode.
  std::function<void(const T&, const ReceiveInfo&)> on_sample;
  /// Set: samples for which it returns non-OK are counted invalid and dropped (logged, rate-limited).
  std::function<Status(const T&)> validator;
};

template <typename T>
class Subscriber {
 public:
  static Expected<Subscriber> create(const Participant& participant, std::string_view topic,
                                     SubscriberOptions<T> options = {}) {
    auto state = std::make_unique<State>();
    state->options = std::move(options);
    state->topic = std::string(topic);  // set before callbacks can run
    State* s = state.get();
    auto core = detail::ReaderCore::create(
        participant, detail::spec_for<T>(topic, state->options.qos), &state->scratch,
        [s](void* sample, const ReceiveInfo& info) { s->on_sample(*static_cast<T*>(sample), info); },
        [s](std::uint64_t n) {
          std::lock_guard<std::mutex> lock(s->mu);
          s->stats.lost += n;
        });
    if (!core) return core.status();
    return Subscriber(std::move(state), std::move(*core));
  }

  /// The newest valid sample not yet taken (take-latest mode), or nothing.
  std::optional<T> take_latest() {
    std::lock_guard<std::mutex> lock(state_->mu);
    std::optional<T> out = std::move(state_->latest);
    state_->latest.reset();
    return out;
  }
  /// Blocks until a valid sample arrives after the previous wait()/take (or one is pending in
  /// take-latest mode); false on timeout.
  bool wait(double timeout_s) {
    std::unique_lock<std::mutex> lock(state_->mu);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    const bool got = state_->cv.wait_until(lock, deadline, [&] { return state_->delivered != state_->waited; });
    state_->waited = state_->delivered;
    return got;
  }
  SubscriberStats stats() const {
    std::lock_guard<std::mutex> lock(state_->mu);
    return state_->stats;
  }
  /// The validator's message for the last rejected sample (OK if none).
  Status last_invalid() const {
    std::lock_guard<std::mutex> lock(state_->mu);
    return state_->last_invalid;
  }
  int matched_publishers() const { return core_->matched(); }
  bool wait_for_publishers(int n, double timeout_s) const { return core_->wait_matched(n, timeout_s); }
  const std::string& topic() const { return core_->topic(); }

 private:
  struct State {
    SubscriberOptions<T> options;
    T scratch;  // Filled by the DDS thread; only touched inside the reader's callback.
    std::string topic;
    mutable std::mutex mu;
    std::condition_variable cv;
    std::optional<T> latest;
    std::uint64_t delivered = 0;
    std::uint64_t waited = 0;
    SubscriberStats stats;
    Status last_invalid;

    void on_sample(T& sample, const ReceiveInfo& info) {
      Status valid = options.validator ? options.validator(sample) : Status::Ok();
      std::uint64_t invalid_count = 0;
      {
        std::lock_guard<std::mutex> lock(mu);
        ++stats.received;
        if (!valid.ok()) {
          invalid_count = ++stats.invalid;
          last_invalid = valid;
        }
      }
      if (!valid.ok()) {
        // First rejection, then every 100th: a bad publisher must not flood the log.
        if (invalid_count == 1 || invalid_count % 100 == 0)
          log::warn(topic, ": dropped invalid sample #", invalid_count, ": ", valid.message());
        return;
      }
      if (options.on_sample) {
        options.on_sample(sample, info);
        std::lock_guard<std::mutex> lock(mu);
        ++delivered;
      } else {
        std::lock_guard<std::mutex> lock(mu);
        if (!latest) latest.emplace();
        std::swap(*latest, sample);  // scratch keeps the older buffers for reuse
        ++delivered;
      }
      cv.notify_all();
    }
  };

  Subscriber(std::unique_ptr<State> state, std::unique_ptr<detail::ReaderCore> core)
      : state_(std::move(state)), core_(std::move(core)) {}

 public:
  Subscriber(Subscriber&&) noexcept = default;
  /// Stops this subscriber's callbacks before its state goes (member-wise assignment would not).
  Subscriber& operator=(Subscriber&& other) noexcept {
    if (this != &other) {
      core_.reset();
      state_ = std::move(other.state_);
      core_ = std::move(other.core_);
    }
    return *this;
  }
  ~Subscriber() { core_.reset(); }

 private:
  // Order matters: core_ is destroyed first (stopping callbacks) while state_ is still alive.
  std::unique_ptr<State> state_;
  std::unique_ptr<detail::ReaderCore> core_;
};

}  // namespace tn::transport
