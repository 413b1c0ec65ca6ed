// `attractor-evaluator serve`: the web dashboard of runs (README "Watch a run
// live", DESIGN.md §3). One HTTP server (cpp-httplib) serves the page
// (evaluator/web/, embedded), JSON endpoints and Server-Sent Events:
//
//   GET /                          the page (uPlot charts, vendored)
//   GET /api/runs                  [{name, dir, dds, status, reason, points, last}]
//   GET /api/runs/NAME/eval?from=N eval.csv rows from N (dashboard.h CurveJson)
//   GET /api/runs/NAME/dds         dds.json counters, per-actor rates, peers, events,
//   evaluator.json GET /api/runs/NAME/status      status, reason, config, success table, switch
//   figure GET /api/runs/NAME/switch.png  the run's switch figure GET /api/events SSE: "eval" (new
//   rows), "dds", "status", "runs"
//
// Sources: each RUN_DIR's files, read through common/run as they change (a
// poll every 0.25 s: eval.csv grows during the run, dds.json is rewritten by
// the learner about once a second); with --run-id, a participant of the run
// (common/dds, loopback-only as every other) reads EvalReport and watches
// discovery: which learner, evaluator and actors are alive, which joined,
// left or were lost (lease expired: killed or cut off).
//
// Thread safety: the poll thread and the HTTP threads share the state under
// one mutex; SSE connections wait on its condition variable.
#pragma once

#include <atomic>
#include <iosfwd>
#include <string>
#include <vector>

#include "common/dds/participant.h"

namespace attractor::dashboard {

struct ServeOptions {
  std::vector<std::string> run_dirs;
  dds::ParticipantOptions participant;  // run_id empty: no DDS
  std::string listen = "127.0.0.1:8080";
  double poll_seconds = 0.25;
  double stale_after = 60.0;  // a run without summary.json and changes for this long: stopped
};

// Checks the options (InputError, one line: no run directory and no run id,
// a run directory that is missing, not a directory or unreadable, a bad
// --listen, a port in use), prints a one-line warning to err when listening
// off loopback (the page has no authentication), prints
// "serving http://HOST:PORT/" to out and serves until *stop is set. Returns
// the exit status (0).
int RunServe(const ServeOptions& options, std::ostream& out, std::ostream& err,
             const std::atomic<bool>* stop);

}  // namespace attractor::dashboard
