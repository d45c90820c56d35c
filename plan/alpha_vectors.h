#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace onral::plan {

/// One alpha vector: the value of a conditional plan starting with `action`, per state.
struct AlphaVector {
  int action = 0;
  std::vector<double> values;
};

/// A policy as alpha vectors over the full state space: V(b) = max_k alpha_k . b, and the
/// best action is the one of the maximizing vector.
struct AlphaVectors {
  int num_states = 0;
  std::vector<AlphaVector> vectors;
};

/// Index of the vector maximizing alpha . belief (first on ties). @throws std::invalid_argument
/// if there is no vector or the belief has the wrong size.
int BestVector(const AlphaVectors& policy, const std::vector<double>& belief);
int BestAction(const AlphaVectors& policy, const std::vector<double>& belief);
double PolicyValue(const AlphaVectors& policy, const std::vector<double>& belief);

/// `.alpha` file: '#' comment lines, then one vector a line: `<action index> v_0 ... v_{S-1}`,
/// full float precision. Written atomically.
void WriteAlphaFile(const std::filesystem::path& path, const AlphaVectors& policy);
/// @throws onral::InputError "<file>:<line>: ..." on malformed lines, values that are not
/// finite, inconsistent lengths, or when expected_num_states > 0 and differs, or when
/// expected_num_actions > 0 and an action index is not below it ("<file>: is a directory" and
/// "<file>: cannot open" for a path that is not a readable file).
AlphaVectors ReadAlphaFile(const std::filesystem::path& path, int expected_num_states = 0,
                           int expected_num_actions = 0);
AlphaVectors ParseAlpha(const std::string& text, const std::string& name,
                        int expected_num_states = 0, int expected_num_actions = 0);

/// SARSOP's `.policy` XML (numObsValue 1, dense vectors), loadable by appl tools.
std::string FormatSarsopPolicy(const AlphaVectors& policy, const std::string& model_name);
void WriteSarsopPolicy(const std::filesystem::path& path, const AlphaVectors& policy,
                       const std::string& model_name);

}  // namespace onral::plan
