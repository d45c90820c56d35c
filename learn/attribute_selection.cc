#include "learn/attribute_selection.h"

#include <algorithm>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

namespace onral::learn {

std::vector<LabeledObjectCounts> CountLabeledObjects(const Dataset& dataset) {
  std::vector<LabeledObjectCounts> counts;
  for (std::size_t a = 0; a < dataset.attributes.size(); ++a) {
    std::set<std::string> positive, negative;
    for (const auto& data : dataset.behaviors) {
      for (std::size_t i = 0; i < data.num_instances(); ++i) {
        if (data.labels[a][i] == 1) positive.insert(data.object[i]);
        if (data.labels[a][i] == 0) negative.insert(data.object[i]);
      }
    }
    counts.push_back({dataset.attributes[a], static_cast<int>(positive.size()),
                      static_cast<int>(negative.size())});
  }
  return counts;
}

std::vector<int> CandidateAttributes(const Dataset& dataset, const SelectionOptions& options) {
  std::vector<int> candidates;
  const auto counts = CountLabeledObjects(dataset);
  for (std::size_t a = 0; a < counts.size(); ++a) {
    if (counts[a].positive >= options.min_positive_objects &&
        counts[a].negative >= options.min_negative_objects) {
      candidates.push_back(static_cast<int>(a));
    }
  }
  return candidates;
}

std::string NoCandidateMessage(const Dataset& dataset, const SelectionOptions& options) {
  auto counts = CountLabeledObjects(dataset);
  std::set<std::string> objects;
  for (const auto& data : dataset.behaviors) objects.insert(data.object.begin(), data.object.end());
  // Closest first: the largest shortfall below either threshold, then the smaller count.
  auto shortfall = [&](const LabeledObjectCounts& c) {
    return std::max(options.min_positive_objects - c.positive, 0) +
           std::max(options.min_negative_objects - c.negative, 0);
  };
  std::stable_sort(counts.begin(), counts.end(), [&](const auto& a, const auto& b) {
    return std::make_pair(shortfall(a), -std::min(a.positive, a.negative)) <
           std::make_pair(shortfall(b), -std::min(b.positive, b.negative));
  });
  std::ostringstream out;
  out << "no attribute has >= " << options.min_positive_objects
      << " positive and >= " << options.min_negative_objects
      << " negative objects (--min-positive, --min-negative) among " << objects.size()
      << " objects; closest:";
  for (std::size_t i = 0; i < counts.size() && i < 3; ++i) {
    out << (i ? "," : "") << ' ' << counts[i].attribute << ' ' << counts[i].positive << " positive/"
        << counts[i].negative << " negative";
  }
  if (counts.empty()) out << " none (labels.csv names no attribute of these objects)";
  int best = 0;
  for (const auto& c : counts) best = std::max(best, std::min(c.positive, c.negative));
  if (best > 0) {
    out << "; --min-positive " << best << " --min-negative " << best << " keeps at least one";
  } else if (!counts.empty()) {
    out << "; no attribute has both a positive and a negative object";
  }
  return out.str();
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
  for (const auto& [attribute, kappas] : best)
    ranked.emplace_back(-kappas.first, -kappas.second, attribute);
  std::sort(ranked.begin(), ranked.end());
  std::vector<std::string> selected;
  for (const auto& [fused, context, attribute] : ranked) {
    if (static_cast<int>(selected.size()) >= options.num_attributes) break;
    selected.push_back(attribute);
  }
  return selected;
}

}  // namespace onral::learn
