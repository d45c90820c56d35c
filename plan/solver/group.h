// A group of states that the observations reveal (beliefs live on its states only): its
// actions' rewards and branches, and the bounds the solver keeps on it.
#pragma once

#include <chrono>
#include <cstddef>
#include <vector>

#include "plan/solver/sawtooth.h"
#include "plan/solver/vector_store.h"

namespace onral::plan::solver_internal {

using Clock = std::chrono::steady_clock;

struct Entry {
  int from, to;  // local indices in the group and in the next group
  double p;      // T(s, a, s') O(z | a, s')
};
struct Branch {
  int observation = 0;
  int next_group = 0;
  bool keeps_belief = false;  // leads back to the same belief (a failed action observing none)
  std::vector<Entry> entries;
};
struct GroupAction {
  int action = 0;
  std::vector<double> reward;
  std::vector<Branch> branches;
};
// Where a product group's belief meets relaxation `relaxation`: its local bit `bit` is the
// relaxation's state, local0/local1 (bit 0/1) in relaxation group `group`.
struct DecompositionTerm {
  int relaxation = 0, bit = 0, group = 0, local0 = 0, local1 = 1;
};

// Where a product group's belief meets a relaxation over several bits: its local state y maps
// to local[y] in the relaxation's group `group` (the projection of a product belief).
struct SubsetTerm {
  int relaxation = 0, group = 0, size = 0;  // size: states of that group
  std::vector<int> local;
  // Where the relaxation's axis d is bit axis_bit[d] of y (complemented where axis_flip[d]),
  // for every y (On-RAL: always), the grid reads the group's marginals instead of the
  // projection: the same quantities, the log-odds of each bit taken once per Upper().
  bool by_bits = false;
  std::vector<int> axis_bit;
  std::vector<char> axis_flip;
};

// One group of states that the observations reveal: beliefs live on its states only.
struct Group {
  std::vector<int> states;
  std::vector<GroupAction> actions;
  VectorStore lower;    // the lower bound's vectors
  SawtoothBound upper;  // the upper bound's corners and points
  // Product groups (states {0,1}^N, beliefs always products): scratch of Upper(), the per-bit
  // marginals.
  std::vector<double> marginals;
  // Product groups bounded by relaxations too: Upper = min(sawtooth, min over terms of U_i).
  std::vector<DecompositionTerm> decomposition;
  std::vector<SubsetTerm> subsets;  // relaxations over 2 or 3 bits (product grids)
  int size() const { return static_cast<int>(states.size()); }
};

// Sets term->by_bits, axis_bit and axis_flip from term->local (`dims` bits of y).
void MapAxesToBits(int dims, SubsetTerm* term);

// Work done since the last look at the clock: Due(units) holds once about kCheckWork units
// (a few tens of microseconds) have gathered, so that a long loop asks Late() often enough
// and a short one not at all. One per loop and thread.
struct WorkMeter {
  static constexpr std::size_t kCheckWork = std::size_t{1} << 16;
  std::size_t work = 0;
  bool Due(std::size_t units) {
    work += units;
    if (work < kCheckWork) return false;
    work = 0;
    return true;
  }
};

}  // namespace onral::plan::solver_internal
