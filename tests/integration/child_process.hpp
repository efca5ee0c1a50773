#pragma once
// A child process of a test: tn::sitl::Process, the supervisor `tn fly` runs its daemons with
// (stdout and stderr to files, SIGKILLed and reaped on destruction if still running). Link tn::sitl.
#include "tn/sitl/process.hpp"

namespace tn::itest {

using ChildProcess = tn::sitl::Process;

}  // namespace tn::itest
