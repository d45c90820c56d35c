#include "session/generation.h"

#include <system_error>
#include <utility>

#include "common/csv.h"
#include "plan/onral_model.h"
#include "plan/solver.h"

namespace onral::session {
namespace fs = std::filesystem;
using nlohmann::json;

void Generation::Load(const fs::path& dir, const std::vector<std::string>& attributes,
                      const std::vector<std::string>& behaviors) {
  dir_ = dir;
  attributes_ = attributes;
  behaviors_ = behaviors;
  models_ = learn::LoadModels(dir / "models");
  std::error_code error;
  theta_ = learn::ReadObservationModel(fs::is_regular_file(dir / kPlanningModelFile, error)
                                           ? dir / kPlanningModelFile
                                           : dir / "observation_model.csv");
  policies_.clear();
  classifiers_.assign(attributes.size(),
                      std::vector<const learn::FusedClassifier*>(behaviors.size(), nullptr));
  for (std::size_t a = 0; a < attributes.size(); ++a) {
    const int ma = models_.AttributeIndex(attributes[a]);
    if (ma < 0)
      throw InputError((dir / "models").string() + ": no models of attribute '" + attributes[a] +
                       "'");
    for (std::size_t b = 0; b < behaviors.size(); ++b) {
      const int mb = models_.BehaviorIndex(behaviors[b]);
      if (mb < 0)
        throw InputError((dir / "models").string() + ": no models of behavior '" + behaviors[b] +
                         "'");
      classifiers_[a][b] = &models_.fused[mb][ma];
    }
  }
}

const QueryPolicy& Generation::Policy(const std::vector<int>& slots, const plan::LoopOptions& loop,
                                      double delta, const std::vector<double>& prior) {
  auto it = policies_.find(slots);
  if (it != policies_.end()) return it->second;
  std::vector<std::string> names;
  std::string query_name;
  for (int a : slots) {
    names.push_back(attributes_[a]);
    query_name += (query_name.empty() ? "" : "+") + attributes_[a];
  }
  plan::OnralModelOptions model = plan::QueryModelOptions(loop, std::move(names), behaviors_);
  model.itrs.delta = delta;  // fixed per generation
  model.prior = prior;
  QueryPolicy built;
  built.pomdp = std::make_unique<plan::Pomdp>(plan::BuildOnralModel(theta_, model));
  if (plan::IsRandom(loop.strategy))
    return policies_.emplace(slots, std::move(built)).first->second;
  const fs::path file = dir_ / "policies" / (query_name + ".alpha");
  std::error_code error;
  if (fs::is_regular_file(file, error)) {
    built.policy = plan::ReadAlphaFile(file, built.pomdp->num_states());
  } else {
    built.policy = plan::SolvePomdp(*built.pomdp, loop.solver).policy;
    plan::WriteAlphaFile(file, built.policy);
  }
  return policies_.emplace(slots, std::move(built)).first->second;
}

json Generation::ThetaOf(const std::vector<int>& slots) const {
  json theta = json::object();
  for (int a : slots) {
    json per = json::object();
    for (const auto& behavior : behaviors_) {
      const auto* e = theta_.Find(attributes_[a], behavior);
      if (e == nullptr) continue;
      per[behavior] = {{"tp", e->tp}, {"fp", e->fp},       {"fn", e->fn},
                       {"tn", e->tn}, {"kappa", e->kappa}, {"n_labeled", e->n_labeled}};
    }
    theta[attributes_[a]] = per;
  }
  return theta;
}

}  // namespace onral::session
