#pragma once
// Syslog priorities for journald (tn::log's lines under systemd).
//
// A service whose stderr goes to the journal (systemd's default StandardError=journal) gets
// $JOURNAL_STREAM = "<device>:<inode>" of that stream. When it names the process's stderr, every
// line tn::log writes starts with the sd-daemon priority prefix (sd-daemon.h: SD_ERR "<3>",
// SD_WARNING "<4>", SD_INFO "<6>", SD_DEBUG "<7>"); journald strips it and files the line at
// that priority, so `journalctl -p warning -u tn-planner` shows warnings and errors only. A child
// whose stderr was redirected elsewhere (a file, a pipe to `tn fly`) no longer matches and writes
// plain lines. Each line of a multi-line message carries the prefix.

#include <string>

#include "tn/core/log.hpp"

namespace tn::log {

/// The syslog priority of a level: debug 7, info 6, warn 4, error 3 (off: 3).
int syslog_priority(Level level);
/// True when $JOURNAL_STREAM names this process's stderr (checked once, at the first log line).
bool journal_stream();
/// Checks $JOURNAL_STREAM against stderr again (after stderr was redirected, and in tests).
void redetect_journal_stream();
/// Writes `line` to stderr as it is (no name, level or time), with the priority prefix when
/// journal_stream(): the daemons' one-line fatal errors ("tn-planner: config.yaml:3: ...").
void write_plain(Level level, const std::string& line);

}  // namespace tn::log
