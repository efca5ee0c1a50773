#include "tn/node/app.hpp"

#include <cstdio>
#include <cstdlib>
#include <utility>

#include "tn/core/log.hpp"
#include "tn/transport/sensor_msgs.hpp"
#include "tn/transport/validate.hpp"

namespace tn::node {

namespace tt = transport;

App::App(AppSpec spec) : spec_(std::move(spec)) {}
App::~App() = default;

std::optional<int> App::parse(int argc, char** argv) {
  log::set_name(spec_.name);
  std::set<std::string> values = spec_.value_flags, flags = spec_.bool_flags;
  values.insert({"config", "vehicle"});
  flags.insert({"help", "check-config"});
  auto args = cli::Args::parse(argc, argv, values, flags);
  if (!args) return fail(2, args.status());
  args_ = std::move(*args);
  if (args_.has("help")) {
    std::fputs(spec_.usage.c_str(), stdout);
    return 0;
  }
  if (!args_.positional().empty()) return fail(2, InvalidArgument("unexpected argument '", args_.positional()[0], "'"));
  if (args_.has("log-level")) {
    auto level = log::parse_level(args_.get("log-level"));
    if (!level) return fail(2, level.status());
    log::set_level(*level);
  }
  return std::nullopt;
}

std::optional<int> App::load_vehicle() {
  auto v = load_vehicle_config(args_.has("vehicle") ? args_.get("vehicle") : default_vehicle_config_path());
  if (!v) return fail(2, v.status());
  vehicle_ = std::move(*v);
  return std::nullopt;
}

std::string App::config_path() const { return resolve_path(args_.get("config", spec_.default_config)); }

Status App::load_config(const std::function<Status(const ConfigNode&)>& load) const {
  auto root = ConfigNode::load_file(config_path());
  if (!root) return root.status();
  TN_RETURN_IF_ERROR(load(*root));
  return root->finish();
}

Status App::load_config(const std::function<Status(const ConfigNode&)>& load, tt::ParticipantOptions& dds) const {
  return load_config([&](const ConfigNode& root) -> Status {
    TN_RETURN_IF_ERROR(load(root));
    auto d = root.child("dds");
    return d ? dds.load(*d) : d.status();
  });
}

std::optional<int> App::check(std::initializer_list<const Status*> all) const {
  for (const Status* s : all)
    if (!s->ok()) return fail(1, *s);
  return std::nullopt;
}

std::optional<int> App::start(tt::ParticipantOptions dds) {
  auto stop = tt::ShutdownFlag::install();
  if (!stop) return fail(1, stop.status());
  stop_ = std::move(*stop);
  if (dds.name.empty()) dds.name = spec_.name;
  auto dp = tt::Participant::create(dds);
  if (!dp) return fail(2, dp.status());
  participant_.emplace(std::move(*dp));
  auto hb = tt::Publisher<tn_msgs::Heartbeat>::create(*participant_, tt::topics::kHeartbeat);
  if (!hb) return fail(1, hb.status());
  heartbeat_pub_.emplace(std::move(*hb));
  return std::nullopt;
}

std::optional<int> App::start() {
  tt::ParticipantOptions dds;
  dds.profile_file = args_.get("profile");
  auto domain = args_.integer("domain", -1);
  if (!domain) return fail(2, domain.status());
  dds.domain_id = *domain;
  return start(std::move(dds));
}

void App::ready() {
  install_stall_hook();
  notify("READY=1");
}

bool App::tick() {
  const bool stalled = maybe_stall(spec_.name.c_str());
  watchdog_.feed();
  return stalled;
}

std::optional<int> App::use_clock(bool sim) {
  sim_ = sim;
  have_clock_ = !sim;
  if (!sim) return std::nullopt;
  tt::SubscriberOptions<tn_msgs::SimClock> o;
  o.validator = [](const tn_msgs::SimClock& m) { return tt::validate(m); };
  o.on_sample = [this](const tn_msgs::SimClock& m, const tt::ReceiveInfo&) {
    sim_clock_.set(m.stamp_ns());
    have_clock_ = true;
  };
  auto sub = tt::Subscriber<tn_msgs::SimClock>::create(*participant_, tt::topics::kClock, o);
  if (!sub) return fail(1, sub.status());
  clock_sub_.emplace(std::move(*sub));
  return std::nullopt;
}

const Clock& App::clock() const {
  return sim_ ? static_cast<const Clock&>(sim_clock_) : static_cast<const Clock&>(system_clock_);
}

tn_msgs::NodeState App::to_msg(Health health) {
  switch (health) {
    case Health::kStarting:
      return tn_msgs::NODE_STATE_STARTING;
    case Health::kRunning:
      return tn_msgs::NODE_STATE_RUNNING;
    case Health::kDegraded:
      return tn_msgs::NODE_STATE_DEGRADED;
    case Health::kStopping:
      break;
  }
  return tn_msgs::NODE_STATE_STOPPING;
}

void App::heartbeat(TimeNs stamp, tn_msgs::NodeState state, std::string_view detail) {
  std::lock_guard<std::mutex> lock(heartbeat_mu_);
  tt::fill_heartbeat(stamp, spec_.name, state, ++heartbeat_seq_, detail, heartbeat_msg_);
  (void)heartbeat_pub_->publish(heartbeat_msg_);
}

void App::exit_now(int code) const {
  notify("STOPPING=1");
  std::fflush(nullptr);
  std::_Exit(code);
}

void App::stop(TimeNs stamp, std::string_view detail) {
  notify("STOPPING=1");
  heartbeat(stamp, tn_msgs::NODE_STATE_STOPPING, detail);
  (void)heartbeat_pub_->wait_for_acknowledgments(0.5);
}

}  // namespace tn::node
