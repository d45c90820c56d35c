// The scan cache (SolverOptions::tuning.scan_cache_entries): the best vector found at beliefs
// scanned before, so that a belief seen again scans only the vectors added since.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#include "plan/solver/vector_store.h"

namespace onral::plan::solver_internal {

// A belief's key: a hash of its group and the bits of its entries.
inline std::uint64_t BeliefKey(int group, const double* b, int n) {
  std::uint64_t h = 0x9E3779B97F4A7C15ull * static_cast<std::uint64_t>(group + 1);
  for (int i = 0; i < n; ++i) {
    std::uint64_t x;
    std::memcpy(&x, b + i, sizeof x);
    h = (h ^ x) * 0xBF58476D1CE4E5B9ull;
    h ^= h >> 31;
  }
  return h;
}

// Per slot the key of a belief, the serial of its best vector and the first serial added after
// that scan. Direct-mapped: a newer belief takes the slot. A hit is exact: the vectors kept
// since are in the same order and still below the remembered one there (the first of equals),
// so only the vectors added since can beat it. (Were two beliefs ever to share a key, the
// vector found would be a valid plan all the same, only not the best one.) 32 bytes a slot.
class ScanCache {
 public:
  // What the cache has for a belief: the index of the first vector added since (`first`), the
  // remembered vector's index (-1: dropped since) and its value there.
  struct Hit {
    std::size_t u = 0;  // Scan()'s belief
    int first = 0, kept = -1;
    double value = 0;
  };
  // Scratch of Scan().
  struct Scratch {
    std::vector<std::size_t> order;
    std::vector<const double*> at;
    std::vector<int> group, best;
    std::vector<double> value, scan;
    std::vector<Hit> hits;
  };
  // A single-belief scan of the newer vectors is worth it where they are at most 1 /
  // kScanRatio of all (a belief in a full batch costs m / 4 single scans: lanes of four).
  static constexpr long kScanRatio = 4;

  ScanCache() = default;  // off: finds nothing, remembers nothing
  // At most max_entries slots (rounded up to a power of two). It starts with 4096 and grows
  // (emptied: it is only a cache) by a count of writes, so the same solve does the same; a
  // large table up front costs page faults that a short solve does not earn back.
  explicit ScanCache(std::size_t max_entries) {
    limit_ = 1;
    while (limit_ < max_entries) limit_ *= 2;
    Reset(4096);
  }
  bool empty() const { return entries_.empty(); }
  std::size_t limit() const { return limit_; }

  bool Lookup(const VectorStore& store, std::uint64_t key, Hit* hit) const {
    if (entries_.empty()) return false;
    const Entry& e = entries_[key & mask_];
    if (e.key != key || e.best_serial < 0) return false;
    const std::vector<long>& serials = store.serials();
    const auto first = std::lower_bound(serials.begin(), serials.end(), e.watermark);
    const auto it = std::lower_bound(serials.begin(), first, e.best_serial);
    hit->first = static_cast<int>(first - serials.begin());
    hit->kept = it != first && *it == e.best_serial ? static_cast<int>(it - serials.begin()) : -1;
    hit->value = e.value;
    return true;
  }
  void Remember(const VectorStore& store, std::uint64_t key, int best, double value) {
    if (entries_.empty()) return;
    entries_[key & mask_] = {key, store.serials()[best], store.next_serial(), value};
    if (++writes_ > 2 * entries_.size() && entries_.size() < limit_) Reset(4 * entries_.size());
  }
  // The best vector at b (and its value) when the cache has b; touches nothing. When the
  // remembered vector was dropped since, the older vectors kept are still at most its value
  // there, so a newer vector above that value is the best.
  bool CachedBest(const VectorStore& store, std::uint64_t key, const double* b, int* best,
                  double* value) const {
    Hit hit;
    return Lookup(store, key, &hit) && ScanNewer(store, b, hit, best, value);
  }
  // The best vector from a hit and the best of a scan that covered the newer vectors (and
  // perhaps some older ones: those are below the remembered value, or equal to it after it);
  // false when that is not known without a full scan (the remembered vector was dropped and
  // nothing newer beats its value).
  static bool Resolve(const Hit& hit, int scan_best, double scan_value, int* best, double* value) {
    if (scan_value > hit.value) {
      *best = scan_best;
      *value = scan_value;
      return true;
    }
    if (hit.kept < 0) return false;
    *best = hit.kept;
    *value = hit.value;
    return true;
  }
  // A hit resolved by a scan of the newer vectors at b alone; false where that is slower than
  // a full scan in a batch (VectorStore::BestAt(): unless they are few) or does not settle it.
  static bool ScanNewer(const VectorStore& store, const double* b, const Hit& hit, int* best,
                        double* value) {
    if (static_cast<long>(store.count() - hit.first) * kScanRatio > store.count()) return false;
    int newer_best = hit.first;
    const double newer_value = hit.first < store.count() ? store.BestFrom(b, hit.first, &newer_best)
                                                         : -std::numeric_limits<double>::infinity();
    return Resolve(hit, newer_best, newer_value, best, value);
  }
  // The best vectors at at[0..count) (belief u in group group[u], whose vectors are
  // store_of(group[u])), read only (threads can share it). Beliefs the cache has scan only the
  // vectors added since: in batches of up to 16 of one group from the earliest of them where
  // that costs less (a policy graph pass finds most of its beliefs with the same mark, the
  // last pass's), else one by one. The others are scanned in full, in runs of one group.
  // `scanned`: the beliefs scanned (their keys in keys[u]), for Remember().
  template <typename StoreOf>
  void Scan(const double* const* at, const int* group, std::size_t count, int* best, double* value,
            std::uint64_t* keys, std::vector<std::size_t>* scanned, Scratch* scratch,
            StoreOf store_of) const {
    scanned->clear();
    std::vector<std::size_t>& missed = scratch->order;
    missed.clear();
    std::vector<Hit>& hits = scratch->hits;
    hits.clear();
    for (std::size_t u = 0; u < count; ++u) {
      const VectorStore& g = store_of(group[u]);
      if (g.count() == 0) continue;
      keys[u] = BeliefKey(group[u], at[u], g.size());
      Hit hit;
      hit.u = u;
      if (!Lookup(g, keys[u], &hit)) {
        missed.push_back(u);
      } else if (hit.first < g.count()) {
        hits.push_back(hit);
      } else if (!Resolve(hit, 0, -std::numeric_limits<double>::infinity(), best + u, value + u)) {
        missed.push_back(u);
      }
    }
    std::stable_sort(hits.begin(), hits.end(), [&](const Hit& a, const Hit& b) {
      return group[a.u] != group[b.u] ? group[a.u] < group[b.u] : a.first < b.first;
    });
    // Costs in single-belief vector scans: a batch of w beliefs costs w / 4 of them per
    // vector (lanes of four), a belief in a full batch m / 4 (kScanRatio).
    int batch_best[16];
    double batch_value[16];
    const double* batch_at[16];
    for (std::size_t i = 0; i < hits.size();) {
      const int gi = group[hits[i].u];
      const VectorStore& g = store_of(gi);
      const long m = g.count();
      std::size_t j = i;
      while (j < hits.size() && j < i + 16 && group[hits[j].u] == gi) ++j;
      const long take = static_cast<long>(j - i), width = take > 8 ? 16 : take > 4 ? 8 : 4;
      long alone = 0;
      for (std::size_t k = i; k < j; ++k) alone += std::min(m - hits[k].first, m / kScanRatio);
      const bool batch = take > 1 && width / 4 * (m - hits[i].first) <= alone;
      if (batch) {
        for (std::size_t k = i; k < j; ++k) batch_at[k - i] = at[hits[k].u];
        g.BestAt(batch_at, static_cast<int>(take), batch_best, batch_value, &scratch->scan,
                 hits[i].first);
      }
      for (std::size_t k = i; k < j; ++k) {
        const Hit& hit = hits[k];
        const bool settled =
            batch ? Resolve(hit, batch_best[k - i], batch_value[k - i], best + hit.u, value + hit.u)
                  : ScanNewer(g, at[hit.u], hit, best + hit.u, value + hit.u);
        (settled ? scanned : &missed)->push_back(hit.u);
      }
      i = j;
    }
    if (!missed.empty()) {
      std::sort(missed.begin(), missed.end(), [&](std::size_t a, std::size_t b) {
        return group[a] != group[b] ? group[a] < group[b] : a < b;
      });
      scratch->at.resize(missed.size());
      scratch->group.resize(missed.size());
      for (std::size_t r = 0; r < missed.size(); ++r) {
        scratch->at[r] = at[missed[r]];
        scratch->group[r] = group[missed[r]];
      }
      scratch->best.assign(missed.size(), 0);
      scratch->value.assign(missed.size(), -std::numeric_limits<double>::infinity());
      BestInRuns(scratch->at.data(), scratch->group.data(), missed.size(), scratch->best.data(),
                 scratch->value.data(), &scratch->scan, store_of);
      for (std::size_t r = 0; r < missed.size(); ++r) {
        best[missed[r]] = scratch->best[r];
        value[missed[r]] = scratch->value[r];
        scanned->push_back(missed[r]);
      }
    }
    std::sort(scanned->begin(), scanned->end());
  }

  // VectorStore::BestAt() over runs: entries [u, e) with one group (group[u] == ... ==
  // group[e - 1]) are scanned together; groups without vectors leave their entries as they are.
  template <typename StoreOf>
  static void BestInRuns(const double* const* at, const int* group, std::size_t count, int* best,
                         double* value, std::vector<double>* scratch, StoreOf store_of) {
    for (std::size_t u = 0; u < count;) {
      std::size_t e = u;
      while (e < count && group[e] == group[u]) ++e;
      const VectorStore& store = store_of(group[u]);
      if (store.count() > 0)
        store.BestAt(at + u, static_cast<int>(e - u), best + u, value + u, scratch);
      u = e;
    }
  }

 private:
  struct Entry {
    std::uint64_t key = 0;
    long best_serial = -1;
    long watermark = 0;
    double value = 0;  // the best vector's value at the belief
  };
  // An empty cache of min(size, limit_) slots (a power of two).
  void Reset(std::size_t size) {
    size = std::min(size, limit_);
    entries_.assign(size, Entry{});
    mask_ = size - 1;
    writes_ = 0;
  }

  std::vector<Entry> entries_;
  std::uint64_t mask_ = 0;
  std::size_t limit_ = 0, writes_ = 0;
};

}  // namespace onral::plan::solver_internal
