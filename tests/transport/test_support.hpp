#pragma once
// Helpers shared by the transport tests.

#include <string>
#include <vector>

#include "tn/transport/participant.hpp"
#include "tn/transport/topics.hpp"

namespace tn::transport::testing {

/// A DDS domain id in [100, 230) for this test process, derived from its pid and `offset`, skipping
/// domains whose shared-memory port files show another process using them.
int test_domain(int offset = 0);
/// Names of the Fast DDS shared-memory port files in /dev/shm of `domain` (ports 7400 + 250·domain +
/// [0, 250)): some process uses that domain while there are any.
std::vector<std::string> domain_shm_files(int domain);
/// Absolute path of a repo file ("config/dds/threadneedle-shm.xml").
std::string repo_path(const std::string& relative);
/// Writes `text` to a fresh file under the temp dir; returns its path.
std::string write_temp_file(const std::string& name, const std::string& text);

/// The QoS each class must have in both profile files.
QosSummary expected_qos(QosClass qos);
/// Checks the loaded writer and reader profiles of every class against expected_qos (gtest asserts).
void expect_profiles_as_configured();

}  // namespace tn::transport::testing
