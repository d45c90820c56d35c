#include "learn/attribute_selection.h"

#include <algorithm>
#include <map>
#include <set>
#include <tuple>

namespace onral::learn {

std::vector<int> CandidateAttributes(const Dataset& dataset, const SelectionOptions& options) {
  std::vector<int> candidates;
  for (std::size_t a = 0; a < dataset.attributes.size(); ++a) {
    std::set<std::string> positive, negative;
    for (const auto& data : dataset.behaviors) {
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        if (data.labels[a][i] == 1) positive.insert(data.object[i]);
        if (data.labels[a][i] == 0) negative.insert(data.object[i]);
      }
    }
    if (static_cast<int>(positive.size()) >= options.min_positive_objects &&
        static_cast<int>(negative.size()) >= options.min_negative_objects) {
      candidates.push_back(static_cast<int>(a));
    }
  }
  return candidates;
}

std::vector<std::string> SelectAttributes(const CrossValidationResult& cv,
                                          const SelectionOptions& options) {
  std::map<std::string, std::pair<double, double>> best;  // attribute -> (fused, context)
  for (const auto& s : cv.behaviors) {
    auto [it, added] = best.emplace(s.attribute, std::make_pair(s.kappa, -1.0));
    if (!added) it->second.first = std::max(it->second.first, s.kappa);
  }
  for (const auto& s : cv.contexts) {
    auto it = best.find(s.attribute);
    if (it != best.end()) it->second.second = std::max(it->second.second, s.kappa);
  }
  std::vector<std::tuple<double, double, std::string>> ranked;
  for (const auto& [attribute, kappas] : best) ranked.emplace_back(-kappas.first, -kappas.second, attribute);
  std::sort(ranked.begin(), ranked.end());
  std::vector<std::string> selected;
  for (const auto& [fused, context, attribute] : ranked) {
    if (static_cast<int>(selected.size()) >= options.num_attributes) break;
    selected.push_back(attribute);
  }
  return selected;
}

}  // namespace onral::learn
