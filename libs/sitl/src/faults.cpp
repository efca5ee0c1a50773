#include "tn/sitl/faults.hpp"

#include <signal.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cstdio>
#include <type_traits>

#include "tn/transport/shm_files.hpp"

namespace tn::sitl {
namespace {

constexpr std::array<std::pair<std::string_view, FaultAction>, 3> kActions{
    {{"kill", FaultAction::kKill}, {"term", FaultAction::kTerm}, {"stall", FaultAction::kStall}}};
constexpr std::array<std::string_view, 4> kDaemons{"tn-driver", "tn-mapper", "tn-planner", "tn-tracker"};

/// Takes the field at the front of `rest` (up to the next '+', 'x' or '/') into `text` and parses
/// it whole as a number: [0-9.] only, digits only for an integer (no sign, no exponent).
template <typename T>
bool take_number(std::string_view& rest, T& value, std::string_view& text) {
  text = rest.substr(0, std::min(rest.find_first_of("+x/"), rest.size()));
  rest.remove_prefix(text.size());
  const bool chars_ok = std::all_of(text.begin(), text.end(), [](char c) {
    return (c >= '0' && c <= '9') || (std::is_floating_point_v<T> && c == '.');
  });
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return !text.empty() && chars_ok && ec == std::errc() && end == text.data() + text.size();
}

/// The bad field of `item`: "--fault 'ITEM': FIELD 'VALUE' what".
Status bad_field(std::string_view item, std::string_view field, std::string_view value, std::string_view what) {
  return InvalidArgument("--fault '", item, "': ", field, " '", value, "' ", what);
}

/// The numbers after '@': T[+D][xN[/P]].
Status parse_timing(std::string_view item, std::string_view rest, FaultSpec& f) {
  std::string_view text;
  if (!take_number(rest, f.t_s, text)) return bad_field(item, "T", text, "is not a time [sim s] (e.g. @2.5)");
  if (!rest.empty() && rest.front() == '+') {
    rest.remove_prefix(1);
    if (!take_number(rest, f.restart_delay_s, text))
      return bad_field(item, "+D", text, "is not a restart delay [wall s] (e.g. +0.5)");
  }
  if (!rest.empty() && rest.front() == 'x') {
    rest.remove_prefix(1);
    if (!take_number(rest, f.count, text)) return bad_field(item, "xN", text, "is not a count (e.g. x10)");
    if (!rest.empty() && rest.front() == '/') {
      rest.remove_prefix(1);
      if (!take_number(rest, f.period_s, text))
        return bad_field(item, "/P", text, "is not a period [sim s] (e.g. x10/1.5)");
    }
  }
  if (!rest.empty())
    return InvalidArgument("--fault '", item, "': '", rest,
                           "' after T is not +D, xN or /P (ACTION:DAEMON@T[+D][xN/P])");
  if (f.count < 1 || f.count > 1000) return InvalidArgument("--fault '", item, "': count N must be in [1, 1000]");
  if (f.restart_delay_s > 60) return InvalidArgument("--fault '", item, "': restart delay D must be <= 60 s");
  return Status::Ok();
}

Expected<FaultSpec> parse_fault(std::string_view item) {
  const std::size_t colon = item.find(':'), at = item.find('@');
  if (colon == std::string_view::npos || at == std::string_view::npos || at < colon)
    return InvalidArgument("--fault '", item,
                           "' is not ACTION:DAEMON@T[+D][xN/P] (ACTION kill|term|stall, DAEMON tn-driver|"
                           "tn-mapper|tn-planner|tn-tracker, e.g. kill:tn-planner@2x10/1.5)");
  FaultSpec f;
  const std::string_view action = item.substr(0, colon), daemon = item.substr(colon + 1, at - colon - 1);
  const auto a = std::find_if(kActions.begin(), kActions.end(), [&](const auto& k) { return k.first == action; });
  if (a == kActions.end()) return bad_field(item, "ACTION", action, "is not kill, term or stall");
  f.action = a->second;
  if (std::find(kDaemons.begin(), kDaemons.end(), daemon) == kDaemons.end())
    return bad_field(item, "DAEMON", daemon, "is not tn-driver, tn-mapper, tn-planner or tn-tracker");
  f.daemon = daemon;
  TN_RETURN_IF_ERROR(parse_timing(item, item.substr(at + 1), f));
  if (f.daemon == "tn-driver" && f.action != FaultAction::kStall)
    return InvalidArgument("--fault '", item, "': the driver is the simulation; only stall applies to it");
  return f;
}

std::uint64_t heartbeats_of(const FaultView& v, const std::string& daemon) {
  const auto it = v.heartbeats.find(daemon);
  return it == v.heartbeats.end() ? 0 : it->second;
}

}  // namespace

std::string_view to_string(FaultAction action) {
  for (const auto& [name, a] : kActions)
    if (a == action) return name;
  return "?";
}

Expected<std::vector<FaultSpec>> parse_fault_schedule(std::string_view text) {
  std::vector<FaultSpec> out;
  while (!text.empty()) {
    const std::size_t comma = text.find(',');
    auto f = parse_fault(text.substr(0, comma));
    if (!f) return f.status();
    out.push_back(std::move(*f));
    if (comma == std::string_view::npos) break;
    text.remove_prefix(comma + 1);  // a trailing comma ends the list
  }
  if (out.empty()) return InvalidArgument("--fault is empty");
  return out;
}

FaultInjector::FaultInjector(std::vector<FaultSpec> schedule, std::function<double()> wall_s, bool quiet)
    : wall_s_(std::move(wall_s)), quiet_(quiet) {
  for (auto& f : schedule) runs_.push_back(Run{std::move(f)});
}

bool FaultInjector::expected_down(const std::string& daemon) const {
  for (const auto& r : runs_)
    if (r.spec.daemon == daemon && (r.phase == Phase::kAwaitExit || r.phase == Phase::kAwaitRestart)) return true;
  return false;
}

Status FaultInjector::step(const FaultView& v, const DaemonLookup& daemon_of) {
  if (v.t_s < 0) return Status::Ok();
  for (Run& r : runs_) {
    Process* d = daemon_of(r.spec.daemon);
    if (!d) continue;
    if (r.phase == Phase::kIdle) {
      if (r.done < r.spec.count && v.t_s >= std::max(r.spec.t_s, r.last_back + r.spec.period_s)) fire(r, *d, v);
      continue;
    }
    FaultEvent& ev = events_[r.event];
    if (!v.tracker_mode.empty()) ev.tracker_modes.insert(v.tracker_mode);
    if (r.phase == Phase::kAwaitExit) {
      if (auto c = d->poll()) {
        ev.exit_code = *c;
        ev.exited_wall_s = r.exit_wall = wall_s_();
        r.phase = Phase::kAwaitRestart;
      } else if (wall_s_() - r.exit_wall > 5.0) {
        d->signal(SIGKILL);  // SIGTERM not honoured within 5 s
      }
    } else if (r.phase == Phase::kAwaitRestart) {
      TN_RETURN_IF_ERROR(restart(r, *d, v));
    } else {
      TN_RETURN_IF_ERROR(await_back(r, *d, v));
    }
  }
  return Status::Ok();
}

void FaultInjector::fire(Run& r, Process& d, const FaultView& v) {
  FaultEvent ev;
  ev.action = r.spec.action;
  ev.daemon = r.spec.daemon;
  ev.index = ++r.done;
  ev.t_s = v.t_s;
  ev.speed_mps = v.speed_mps;
  r.plans_at_fire = v.plans;
  r.event = events_.size();
  if (!v.tracker_mode.empty()) ev.tracker_modes.insert(v.tracker_mode);
  events_.push_back(ev);
  if (!quiet_)
    std::printf("fly: fault %s %s #%d at sim %.2f s (speed %.2f m/s)\n", to_string(ev.action).data(), ev.daemon.c_str(),
                ev.index, v.t_s, v.speed_mps);
  if (r.spec.action == FaultAction::kStall) {
    // The stall blocks the loop; "back" is the first heartbeat after one more than now.
    d.signal(SIGUSR2);
    r.hb_at_restart = heartbeats_of(v, r.spec.daemon);
    r.phase = Phase::kAwaitBack;
    return;
  }
  if (r.spec.action == FaultAction::kKill)
    for (const auto& f : transport::shm_files_locked_by(d.pid())) shm_files_killed_.insert(f);
  d.signal(r.spec.action == FaultAction::kKill ? SIGKILL : SIGTERM);
  r.exit_wall = wall_s_();
  r.phase = Phase::kAwaitExit;
}

Status FaultInjector::restart(Run& r, Process& d, const FaultView& v) {
  if (wall_s_() < r.exit_wall + r.spec.restart_delay_s) return Status::Ok();
  FaultEvent& ev = events_[r.event];
  ev.plans_while_down = v.plans - r.plans_at_fire;
  if (!d.restart(next_participant_id())) return InvalidArgument("cannot restart ", d.name());
  ev.restarted_s = v.t_s;
  r.restart_wall = wall_s_();
  r.hb_at_restart = heartbeats_of(v, r.spec.daemon);
  r.plans_at_restart = v.plans;
  r.phase = Phase::kAwaitBack;
  return Status::Ok();
}

Status FaultInjector::await_back(Run& r, Process& d, const FaultView& v) {
  FaultEvent& ev = events_[r.event];
  const bool stall = r.spec.action == FaultAction::kStall;
  const std::uint64_t hb = heartbeats_of(v, r.spec.daemon);
  const bool back =
      r.spec.daemon == "tn-planner" && !stall ? v.plans > r.plans_at_restart : hb > r.hb_at_restart + (stall ? 1 : 0);
  if (!stall && hb == r.hb_at_restart && wall_s_() - r.restart_wall > 5.0 && ev.retries < 5) {
    // The new instance has not said a word in 5 s (seen after SIGKILLs: a restarted participant
    // that never hears the driver's clock): what a watchdog would do.
    if (!quiet_)
      std::printf("fly: fault %s %s #%d: the restarted instance is silent after 5 s: SIGKILL, start again\n",
                  to_string(ev.action).data(), ev.daemon.c_str(), ev.index);
    for (const auto& f : transport::shm_files_locked_by(d.pid())) shm_files_killed_.insert(f);
    d.signal(SIGKILL);
    d.stop(1.0);
    ++ev.retries;
    if (!d.restart(next_participant_id())) return InvalidArgument("cannot restart ", d.name());
    r.restart_wall = wall_s_();
    return Status::Ok();
  }
  if (back) {
    ev.back_s = r.last_back = v.t_s;
    r.phase = Phase::kIdle;
    if (!quiet_)
      std::printf("fly: fault %s %s #%d: back at sim %.2f s (%.2f s after the injection)\n",
                  to_string(ev.action).data(), ev.daemon.c_str(), ev.index, v.t_s, v.t_s - ev.t_s);
  }
  return Status::Ok();
}

}  // namespace tn::sitl
