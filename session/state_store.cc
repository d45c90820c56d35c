#include "session/state_store.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <fstream>
#include <stdexcept>
#include <system_error>
#include <utility>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/json_strict.h"

namespace onral::session {
namespace fs = std::filesystem;

StateStore::StateStore(fs::path dir) : dir_(std::move(dir)) {
  std::error_code error;
  fs::create_directories(dir_, error);
  CheckWritableFolder(dir_, "--state");
  const fs::path path = dir_ / "lock";
  lock_fd_ = ::open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  if (lock_fd_ < 0) throw InputError("--state " + dir_.string() + ": cannot create its lock file");
  if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(lock_fd_);
    throw std::runtime_error("--state " + dir_.string() +
                             ": another onral-session is using it (its lock is held)");
  }
  try {
    RemoveStaleTemporaryFiles(dir_, true);  // left by a session that was killed
  } catch (...) {
    ::close(lock_fd_);  // no destructor runs for a constructor that throws
    throw;
  }
}

StateStore::~StateStore() {
  if (lock_fd_ >= 0) ::close(lock_fd_);
}

fs::path StateStore::GenerationDir(int generation) const {
  return dir_ / ("gen_" + std::to_string(generation));
}

fs::path StateStore::JournalPath() const { return dir_ / "instances.jsonl"; }

fs::path StateStore::ExtractDir() const { return dir_ / "extract"; }

bool StateStore::HasState() const {
  std::error_code error;
  return fs::exists(dir_ / "session.json", error);
}

SessionState StateStore::Load(std::size_t num_attributes, std::size_t num_behaviors) const {
  const fs::path path = dir_ / "session.json";
  try {
    SessionState state = StateFromJson(ParseJsonStrictly(ReadFile(path), path.string()));
    CheckState(state, num_attributes, num_behaviors);
    return state;
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {
    throw InputError(path.string() + ": " + e.what());
  }
}

void StateStore::Commit(const SessionState& state) const {
  WriteFileAtomically(dir_ / "session.json", StateToJson(state).dump() + "\n");
}

void StateStore::StartJournal() const { std::ofstream(JournalPath(), std::ios::trunc).close(); }

void StateStore::AppendToJournal(const std::string& lines) const {
  std::ofstream out(JournalPath(), std::ios::app | std::ios::binary);
  out << lines;
  out.flush();
  if (!out) throw std::runtime_error(JournalPath().string() + ": cannot append");
}

void StateStore::ReplayJournal(std::uintmax_t bytes, std::size_t count,
                               const std::function<void(const nlohmann::json&)>& apply) const {
  const fs::path path = JournalPath();
  std::error_code error;
  const std::uintmax_t size = fs::exists(path, error) ? fs::file_size(path) : 0;
  if (size < bytes) {
    throw InputError(path.string() + ": shorter (" + std::to_string(size) +
                     " bytes) than session.json records (" + std::to_string(bytes) + ")");
  }
  if (size > bytes) fs::resize_file(path, bytes);
  std::ifstream in(path);
  std::string line;
  std::size_t lines = 0;
  while (std::getline(in, line)) {
    ++lines;
    const std::string where = path.string() + ":" + std::to_string(lines);
    try {
      apply(ParseJsonStrictly(line, where));
    } catch (const InputError&) {
      throw;
    } catch (const std::exception& e) {  // a field missing, of the wrong type or out of range
      throw InputError(where + ": " + e.what());
    }
  }
  if (lines != count) {
    throw InputError(path.string() + ": " + std::to_string(lines) +
                     " instances, session.json records " + std::to_string(count));
  }
}

void StateStore::RemoveOtherGenerations(int generation) const {
  const std::string keep = GenerationDir(generation).filename().string();
  for (const auto& entry : fs::directory_iterator(dir_)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_directory() && name.rfind("gen_", 0) == 0 && name != keep)
      fs::remove_all(entry.path());
  }
}

}  // namespace onral::session
