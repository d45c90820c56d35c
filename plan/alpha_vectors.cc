#include "plan/alpha_vectors.h"

#include <charconv>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"
#include "plan/cassandra_format.h"

namespace onral::plan {
namespace {

double Dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

// Text for an XML attribute value: a model path may hold & < > " or '.
std::string XmlEscaped(const std::string& text) {
  std::string out;
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      case '\'':
        out += "&apos;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace

int BestVector(const AlphaVectors& policy, const std::vector<double>& belief) {
  if (policy.vectors.empty()) throw std::invalid_argument("policy has no alpha vector");
  if (static_cast<int>(belief.size()) != policy.num_states) {
    throw std::invalid_argument("belief has " + std::to_string(belief.size()) +
                                " entries, the policy " + std::to_string(policy.num_states) +
                                " states");
  }
  int best = 0;
  double best_value = Dot(policy.vectors[0].values, belief);
  for (std::size_t k = 1; k < policy.vectors.size(); ++k) {
    double v = Dot(policy.vectors[k].values, belief);
    if (v > best_value) {
      best_value = v;
      best = static_cast<int>(k);
    }
  }
  return best;
}

int BestAction(const AlphaVectors& policy, const std::vector<double>& belief) {
  return policy.vectors[BestVector(policy, belief)].action;
}

double PolicyValue(const AlphaVectors& policy, const std::vector<double>& belief) {
  return Dot(policy.vectors[BestVector(policy, belief)].values, belief);
}

void WriteAlphaFile(const std::filesystem::path& path, const AlphaVectors& policy) {
  std::string out = "# onral alpha vectors: action index, then one value per state\n";
  out += "# states " + std::to_string(policy.num_states) + " vectors " +
         std::to_string(policy.vectors.size()) + "\n";
  for (const auto& v : policy.vectors) {
    out += std::to_string(v.action);
    for (double x : v.values) out += ' ' + FormatDouble(x);
    out += '\n';
  }
  WriteFileAtomically(path, out);
}

AlphaVectors ParseAlpha(const std::string& text, const std::string& name, int expected_num_states,
                        int expected_num_actions) {
  AlphaVectors policy;
  policy.num_states = expected_num_states;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  auto fail = [&](const std::string& message) {
    throw InputError(name + ":" + std::to_string(line_number) + ": " + message);
  };
  while (std::getline(in, line)) {
    ++line_number;
    std::string_view view = Trim(line);
    if (view.empty() || view.front() == '#') continue;
    std::istringstream fields{std::string(view)};
    std::string token;
    AlphaVector vector;
    bool first = true;
    while (fields >> token) {
      if (first) {
        int action = -1;
        auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), action);
        if (ec != std::errc() || ptr != token.data() + token.size() || action < 0) {
          fail("expected an action index, got '" + ShownToken(token) + "'");
        }
        if (expected_num_actions > 0 && action >= expected_num_actions) {
          fail("action index " + token + " is out of range (the model has " +
               std::to_string(expected_num_actions) + " actions, 0 to " +
               std::to_string(expected_num_actions - 1) + ")");
        }
        vector.action = action;
        first = false;
        continue;
      }
      double value;
      if (!ParseDouble(token, &value)) fail("expected a number, got '" + ShownToken(token) + "'");
      if (!std::isfinite(value)) fail("value " + token + " is not finite");
      vector.values.push_back(value);
    }
    if (vector.values.empty()) fail("a vector needs an action and at least one value");
    if (policy.num_states == 0) policy.num_states = static_cast<int>(vector.values.size());
    if (static_cast<int>(vector.values.size()) != policy.num_states) {
      fail("expected " + std::to_string(policy.num_states) + " values, got " +
           std::to_string(vector.values.size()));
    }
    policy.vectors.push_back(std::move(vector));
  }
  if (policy.vectors.empty()) throw InputError(name + ": no alpha vector");
  return policy;
}

AlphaVectors ReadAlphaFile(const std::filesystem::path& path, int expected_num_states,
                           int expected_num_actions) {
  return ParseAlpha(ReadInputFile(path), path.string(), expected_num_states, expected_num_actions);
}

std::string FormatSarsopPolicy(const AlphaVectors& policy, const std::string& model_name) {
  std::string out = "<?xml version='1.0' encoding='ISO-8859-1'?>\n";
  out += "<Policy version=\"0.1\" type=\"value\" model=\"" + XmlEscaped(model_name) +
         "\" xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" "
         "xsi:noNamespaceSchemaLocation=\"policyx.xsd\">\n";
  out += "<AlphaVector vectorLength=\"" + std::to_string(policy.num_states) +
         "\" numObsValue=\"1\" numVectors=\"" + std::to_string(policy.vectors.size()) + "\">\n";
  for (const auto& v : policy.vectors) {
    out += "<Vector action=\"" + std::to_string(v.action) + "\" obsValue=\"0\">";
    for (double x : v.values) out += FormatDouble(x) + ' ';
    out += "</Vector>\n";
  }
  out += "</AlphaVector> </Policy>\n";
  return out;
}

void WriteSarsopPolicy(const std::filesystem::path& path, const AlphaVectors& policy,
                       const std::string& model_name) {
  WriteFileAtomically(path, FormatSarsopPolicy(policy, model_name));
}

}  // namespace onral::plan
