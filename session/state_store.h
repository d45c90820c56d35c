#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "session/session_state.h"

namespace onral::session {

/// A session's state folder (docs/session.md): session.json, replaced atomically, the journal
/// instances.jsonl, the folders gen_<g>/, and its lock (flock), held while this object lives.
class StateStore {
 public:
  /// Creates the folder if missing, checks it is writable, takes the lock, removes a killed
  /// session's temporary files. @throws InputError; std::runtime_error if the lock is held.
  explicit StateStore(std::filesystem::path dir);
  ~StateStore();
  StateStore(const StateStore&) = delete;
  StateStore& operator=(const StateStore&) = delete;

  std::filesystem::path GenerationDir(int generation) const;
  std::filesystem::path JournalPath() const;
  std::filesystem::path ExtractDir() const;  // extract's per-trial cache and trial links

  /// Whether session.json exists (else the state is new).
  bool HasState() const;
  /// session.json, checked against a dataset of `num_attributes` slots and `num_behaviors` POMDP
  /// behaviors (CheckState()). @throws InputError naming it and what is wrong.
  SessionState Load(std::size_t num_attributes, std::size_t num_behaviors) const;
  /// Replaces session.json atomically (temporary file, rename).
  void Commit(const SessionState& state) const;

  /// Starts an empty journal (first use).
  void StartJournal() const;
  /// Appends whole lines to the journal. @throws std::runtime_error when it cannot.
  void AppendToJournal(const std::string& lines) const;
  /// Calls `apply` on each committed record: the journal's first `bytes`, `count` lines (lines
  /// past them, a kill before session.json, are cut off). @throws InputError naming it.
  void ReplayJournal(std::uintmax_t bytes, std::size_t count,
                     const std::function<void(const nlohmann::json&)>& apply) const;

  /// Removes every generation folder but `generation`'s (a retraining killed before
  /// session.json named it leaves a newer one).
  void RemoveOtherGenerations(int generation) const;

 private:
  std::filesystem::path dir_;
  int lock_fd_ = -1;
};

}  // namespace onral::session
