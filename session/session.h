#pragma once

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "plan/experiment/loop.h"

namespace onral::session {

/// Options of Session::Open() (docs/session.md). Defaults: the loop's options of an
/// experiment config, retraining after a batch of labeled queries as the experiments do.
struct SessionOptions {
  std::filesystem::path state_dir;    // everything the session keeps (created when missing)
  std::filesystem::path dataset_dir;  // a learned dataset folder (features/, labels.csv, costs.csv,
                                      // attributes.txt, models/)
  /// Relative trial folders of `observed` are taken relative to it (empty: the working folder).
  std::filesystem::path recordings_dir;
  /// The loop's options (strategy, costs, ITRS weights, solver, learn); an experiment config.
  plan::LoopOptions loop;
  /// Labeled queries that trigger a retraining; 0: the loop's trials_per_batch (40 for N = 1).
  int batch = 0;
  bool always_learn =
      false;            // N > 1: learn from wrong answers too (their labels are still the truth)
  int num_threads = 1;  // extraction and learning; any count gives the same answers
  /// @throws std::invalid_argument naming the field.
  void Validate() const;
};

/// A live On-RAL loop driven one request at a time (the line protocol of docs/session.md):
/// query, observed, failed, label, cancel, retrain, status. Every state change is written under
/// state_dir atomically before Handle() returns its reply, so a session killed at any point
/// and opened again on the same state answers the next request exactly as the killed one
/// would have. One session at a time per state_dir (a lock held while the object lives).
class Session {
 public:
  /// Loads the dataset folder and the state (initialising it on first use, resuming it
  /// otherwise). @throws InputError naming the file, flag or field; std::runtime_error when
  /// another session holds the state's lock.
  static std::unique_ptr<Session> Open(const SessionOptions& options);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// One request (a JSON object) in, one reply (a JSON object, one line) out. A malformed or
  /// out-of-order request gets {"error": "..."} and changes nothing.
  std::string Handle(const std::string& request);

  class Impl;

 private:
  explicit Session(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace onral::session
