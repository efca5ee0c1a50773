// The DDS domain: not 0 by default, one setting for every participant of a deployment. Each case
// runs in a forked child (Fast DDS profile names are process-wide, so each child loads its own
// profile file); the child creates a real participant and reports the domain it joined.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include "test_support.hpp"
#include "tn/transport/participant.hpp"
#include "tn/transport/spy.hpp"

namespace tn::transport {
namespace {

/// The shared-memory test profile with `<domainId>` set (or as shipped when `domain` < 0).
std::string profile_with_domain(int domain, const std::string& name) {
  std::ifstream in(testing::repo_path(kShmProfileFile));
  std::stringstream buf;
  buf << in.rdbuf();
  std::string text = buf.str();
  if (domain >= 0) {
    const std::string tag = "<participant profile_name=\"tn_participant\">";
    const auto at = text.find(tag);
    EXPECT_NE(at, std::string::npos);
    text.insert(at + tag.size(), "\n      <domainId>" + std::to_string(domain) + "</domainId>");
  }
  return testing::write_temp_file(name, text);
}

struct ChildResult {
  int exit_code = -1;
  std::string out;  ///< What the child wrote: "domain N" or the error.
};

/// Forks; the child runs `body` (returning its text and exit code) with `env_domain` as
/// $TN_DDS_DOMAIN ("" unset).
template <typename F>
ChildResult in_child(const std::string& env_domain, F body) {
  int fds[2];
  EXPECT_EQ(::pipe(fds), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(fds[0]);
    if (env_domain.empty())
      ::unsetenv(kDomainEnv);
    else
      ::setenv(kDomainEnv, env_domain.c_str(), 1);
    auto [code, text] = body();
    (void)!::write(fds[1], text.data(), text.size());
    ::close(fds[1]);
    std::_Exit(code);
  }
  ::close(fds[1]);
  ChildResult r;
  char buf[512];
  for (ssize_t n; (n = ::read(fds[0], buf, sizeof buf)) > 0;) r.out.append(buf, static_cast<std::size_t>(n));
  ::close(fds[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return r;
}

ChildResult participant_domain(const std::string& profile, const std::string& env_domain, int requested = -1) {
  return in_child(env_domain, [&]() -> std::pair<int, std::string> {
    ParticipantOptions o;
    o.profile_file = profile;
    o.domain_id = requested;
    auto p = Participant::create(o);
    if (!p) return {1, p.status().message()};
    return {0, "domain " + std::to_string(p->domain_id())};
  });
}

TEST(Domain, DefaultIsNotZero) {
  EXPECT_NE(kDefaultDomainId, 0) << "domain 0 is the default of every Fast DDS and ROS 2 process";
  EXPECT_GE(kDefaultDomainId, 1);
  EXPECT_LE(kDefaultDomainId, kMaxDomainId);
  ::unsetenv(kDomainEnv);
  EXPECT_EQ(*resolve_domain_id(-1), kDefaultDomainId);
}

TEST(Domain, ShippedProfilesLeaveTheDefault) {
  // Neither shipped profile sets a domain of its own: the stack's domain is one value for both.
  for (const char* f : {kShmProfileFile, kDefaultProfileFile}) {
    auto r = participant_domain(testing::repo_path(f), "");
    EXPECT_EQ(r.exit_code, 0) << f << ": " << r.out;
    EXPECT_EQ(r.out, "domain " + std::to_string(kDefaultDomainId)) << f;
  }
}

TEST(Domain, ProfileDomainIdIsTheDeploymentsOneSetting) {
  const int d = testing::test_domain(3);
  const std::string file = profile_with_domain(d, "domain_profile.xml");
  // A participant and a spy (what `tn spy` uses) on the same file land on the same domain.
  auto r = participant_domain(file, "");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(r.out, "domain " + std::to_string(d));
  auto s = in_child("", [&]() -> std::pair<int, std::string> {
    spy::SpyOptions o;
    o.participant.profile_file = file;
    auto sp = spy::Spy::create(o);
    if (!sp) return {1, sp.status().message()};
    return {0, "domain " + std::to_string((*sp)->domain_id())};
  });
  EXPECT_EQ(s.exit_code, 0) << s.out;
  EXPECT_EQ(s.out, "domain " + std::to_string(d));
  // $TN_DDS_DOMAIN and an explicit id still win over the file.
  const int e = testing::test_domain(5);
  r = participant_domain(file, std::to_string(e));
  EXPECT_EQ(r.out, "domain " + std::to_string(e));
  const int x = testing::test_domain(9);
  r = participant_domain(file, std::to_string(e), x);
  EXPECT_EQ(r.out, "domain " + std::to_string(x));
}

TEST(Domain, OutOfRangeProfileDomainNamesTheFile) {
  const std::string file = profile_with_domain(300, "domain_bad.xml");
  auto r = participant_domain(file, "");
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find(file), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("300"), std::string::npos) << r.out;
}

TEST(Domain, BadEnvironmentNamesTheVariable) {
  auto r = participant_domain(testing::repo_path(kShmProfileFile), "0x2a");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find(kDomainEnv), std::string::npos) << r.out;
}

}  // namespace
}  // namespace tn::transport
