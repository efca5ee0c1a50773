// Type-erased DDS writer and reader cores behind Publisher<T> / Subscriber<T>.
#include "tn/transport/pubsub.hpp"

#include <chrono>
#include <condition_variable>
#include <fastdds/dds/core/status/StatusMask.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <mutex>

#include "internal.hpp"

namespace tn::transport::detail {

namespace dds = eprosima::fastdds::dds;

namespace {

/// Counts matched peers and lets callers wait for a number of them.
class MatchCounter {
 public:
  void set(int current) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      count_ = current;
    }
    cv_.notify_all();
  }
  int get() const {
    std::lock_guard<std::mutex> lock(mu_);
    return count_;
  }
  bool wait(int n, double timeout_s) const {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [&] { return count_ >= n; });
  }

 private:
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;
  int count_ = 0;
};

Duration_t to_duration(double s) {
  if (!(s > 0)) return Duration_t(0, 0);
  const auto sec = static_cast<std::int32_t>(s);
  return Duration_t(sec, static_cast<std::uint32_t>((s - sec) * 1e9));
}

TimeNs to_ns(const eprosima::fastrtps::rtps::Time_t& t) {
  return static_cast<TimeNs>(t.seconds()) * kNsPerSec + static_cast<TimeNs>(t.nanosec());
}

}  // namespace

// ---------------------------------------------------------------- writer

struct WriterCore::Impl : public dds::DataWriterListener {
  std::shared_ptr<Participant::Impl> participant;
  dds::DataWriter* writer = nullptr;
  std::string topic;
  QosClass qos = QosClass::kEvent;
  MatchCounter matched;

  void on_publication_matched(dds::DataWriter*, const dds::PublicationMatchedStatus& info) override {
    matched.set(info.current_count);
  }
};

Expected<std::unique_ptr<WriterCore>> WriterCore::create(const Participant& participant, const EndpointSpec& spec) {
  auto impl = std::make_unique<Impl>();
  impl->participant = participant.impl();
  impl->topic = spec.topic;
  auto topic = impl->participant->topic(spec, &impl->qos);
  if (!topic) return topic.status();
  const std::string profile = writer_profile_name(impl->qos);
  impl->writer =
      impl->participant->publisher->create_datawriter_with_profile(*topic, profile, impl.get(), dds::StatusMask::all());
  if (impl->writer == nullptr)
    return Error(ErrorCode::kFailed, "topic ", spec.topic, ": creating a DDS writer with profile '", profile,
                 "' failed; see the Fast DDS log above");
  return std::unique_ptr<WriterCore>(new WriterCore(std::move(impl)));
}

WriterCore::WriterCore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

WriterCore::~WriterCore() {
  if (impl_ && impl_->writer != nullptr) {
    impl_->writer->set_listener(nullptr);
    impl_->participant->publisher->delete_datawriter(impl_->writer);
  }
}

Status WriterCore::write(const void* sample) {
  // Fast DDS takes a non-const pointer but does not modify the sample.
  if (!impl_->writer->write(const_cast<void*>(sample)))
    return Error(ErrorCode::kFailed, "topic ", impl_->topic, ": DDS write failed (see the Fast DDS log)");
  return Status::Ok();
}

int WriterCore::matched() const { return impl_->matched.get(); }
bool WriterCore::wait_matched(int n, double timeout_s) const { return impl_->matched.wait(n, timeout_s); }

Status WriterCore::wait_acknowledged(double timeout_s) {
  const auto rc = impl_->writer->wait_for_acknowledgments(to_duration(timeout_s));
  if (rc == ReturnCode_t::RETCODE_OK) return Status::Ok();
  if (rc == ReturnCode_t::RETCODE_TIMEOUT)
    return Error(ErrorCode::kTimeout, "topic ", impl_->topic, ": samples not acknowledged within ", timeout_s, " s");
  return Error(ErrorCode::kFailed, "topic ", impl_->topic, ": wait_for_acknowledgments: ", return_code_text(rc()));
}

const std::string& WriterCore::topic() const { return impl_->topic; }
QosClass WriterCore::qos() const { return impl_->qos; }

// ---------------------------------------------------------------- reader

struct ReaderCore::Impl : public dds::DataReaderListener {
  std::shared_ptr<Participant::Impl> participant;
  dds::DataReader* reader = nullptr;
  std::string topic;
  QosClass qos = QosClass::kEvent;
  MatchCounter matched;
  void* scratch = nullptr;
  OnSample on_sample;
  OnLost on_lost;
  SystemClock clock;

  // Held while a callback runs; `closing` stops further callbacks before the reader is deleted.
  std::mutex callback_mu;
  bool closing = false;

  void on_data_available(dds::DataReader* r) override {
    std::lock_guard<std::mutex> lock(callback_mu);
    if (closing) return;
    dds::SampleInfo info;
    while (r->take_next_sample(scratch, &info) == ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;  // dispose / unregister notifications
      ReceiveInfo ri;
      ri.receive_ns = clock.now();
      ri.source_stamp_ns = to_ns(info.source_timestamp);
      on_sample(scratch, ri);
    }
  }
  void on_subscription_matched(dds::DataReader*, const dds::SubscriptionMatchedStatus& info) override {
    matched.set(info.current_count);
  }
  void on_sample_lost(dds::DataReader*, const dds::SampleLostStatus& status) override {
    if (status.total_count_change > 0 && on_lost) on_lost(static_cast<std::uint64_t>(status.total_count_change));
  }
};

Expected<std::unique_ptr<ReaderCore>> ReaderCore::create(const Participant& participant, const EndpointSpec& spec,
                                                         void* scratch, OnSample on_sample, OnLost on_lost) {
  auto impl = std::make_unique<Impl>();
  impl->participant = participant.impl();
  impl->topic = spec.topic;
  impl->scratch = scratch;
  impl->on_sample = std::move(on_sample);
  impl->on_lost = std::move(on_lost);
  auto topic = impl->participant->topic(spec, &impl->qos);
  if (!topic) return topic.status();
  const std::string profile = reader_profile_name(impl->qos);
  impl->reader = impl->participant->subscriber->create_datareader_with_profile(*topic, profile, impl.get(),
                                                                               dds::StatusMask::all());
  if (impl->reader == nullptr)
    return Error(ErrorCode::kFailed, "topic ", spec.topic, ": creating a DDS reader with profile '", profile,
                 "' failed; see the Fast DDS log above");
  return std::unique_ptr<ReaderCore>(new ReaderCore(std::move(impl)));
}

ReaderCore::ReaderCore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

ReaderCore::~ReaderCore() {
  if (!impl_ || impl_->reader == nullptr) return;
  {
    std::lock_guard<std::mutex> lock(impl_->callback_mu);  // waits for a running callback
    impl_->closing = true;
  }
  impl_->reader->set_listener(nullptr);
  impl_->participant->subscriber->delete_datareader(impl_->reader);
}

int ReaderCore::matched() const { return impl_->matched.get(); }
bool ReaderCore::wait_matched(int n, double timeout_s) const { return impl_->matched.wait(n, timeout_s); }
const std::string& ReaderCore::topic() const { return impl_->topic; }
QosClass ReaderCore::qos() const { return impl_->qos; }

}  // namespace tn::transport::detail
