#pragma once
// The /dev/shm files of Fast DDS's shared-memory transport, as seen from outside the library.
//
// Fast DDS 2.9 names each segment and port `fastrtps_<name>` and keeps beside it a lock file
// (`_el`, held exclusively by the one listener or segment owner; `_sl`, shared by the listeners
// of a multicast port) flock()ed while in use. Every process that uses a segment or port has it
// mmap()ed. Fast DDS removes a port only when its in-segment reference count drops to zero and the
// port is still marked healthy, so a port a SIGKILLed process had opened (its reference is never
// dropped) or one the watchdog marked unhealthy under load outlives everyone; the next
// participant that gets the same port id reuses the file and cannot remove it either.
// remove_unused_shm_files() is the missing "last one out": a file nobody maps and whose lock
// nobody holds is used by no process, so removing it is safe — the check `fastdds shm clean`
// makes, restricted to the files one process used.

#include <set>
#include <string>

namespace tn::transport {

/// The /dev/shm/fastrtps_* lock files process `pid` holds an flock on (per /proc/locks), and
/// each one's segment where it exists: the files that process owns.
std::set<std::string> shm_files_locked_by(int pid);

/// The /dev/shm/fastrtps_* files process `pid` holds a lock on or has mapped (per /proc/PID/maps).
std::set<std::string> shm_files_used_by(int pid);

/// For each segment among `files` (a segment or its `_el`/`_sl` lock file): if no process maps
/// the segment and nobody holds a lock on its lock files, removes the segment, its lock files and
/// (ports) its named mutex. Returns the number of fastrtps_* files removed. Never throws; a file
/// in use or one this process cannot open is left alone.
int remove_unused_shm_files(const std::set<std::string>& files);

}  // namespace tn::transport
