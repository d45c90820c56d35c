#include "plan/cassandra_format.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <system_error>
#include <unordered_map>

#include "common/atomic_file.h"
#include "common/csv.h"
#include "common/format.h"

namespace onral::plan {
namespace {

struct Token {
  std::string_view text;
  int line = 0;
};

std::vector<Token> Tokenize(std::string_view text) {
  std::vector<Token> tokens;
  int line = 1;
  std::size_t i = 0, n = text.size();
  while (i < n) {
    char c = text[i];
    if (c == '\n') {
      ++line;
      ++i;
    } else if (c == ' ' || c == '\t' || c == '\r') {
      ++i;
    } else if (c == '#') {
      while (i < n && text[i] != '\n') ++i;
    } else if (c == ':') {
      tokens.push_back({text.substr(i, 1), line});
      ++i;
    } else {
      std::size_t start = i;
      while (i < n && text[i] != ' ' && text[i] != '\t' && text[i] != '\r' && text[i] != '\n' &&
             text[i] != ':' && text[i] != '#') {
        ++i;
      }
      tokens.push_back({text.substr(start, i - start), line});
    }
  }
  return tokens;
}

bool ToNumber(std::string_view text, double* value) {
  if (text.empty()) return false;
  if (text.front() == '+') text.remove_prefix(1);
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && ptr == text.data() + text.size();
}

bool ToIndex(std::string_view text, int* value) {
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), *value);
  return ec == std::errc() && ptr == text.data() + text.size() && *value >= 0;
}

// A token of digits with an optional sign: a count, not a name (Cassandra names start with a
// letter), however large.
bool LooksLikeInteger(std::string_view text) {
  if (!text.empty() && (text.front() == '-' || text.front() == '+')) text.remove_prefix(1);
  if (text.empty()) return false;
  for (char c : text) {
    if (c < '0' || c > '9') return false;
  }
  return true;
}

bool IsPreambleKeyword(std::string_view t) {
  return t == "discount" || t == "values" || t == "states" || t == "actions" ||
         t == "observations" || t == "start";
}

// The most rewards specific to an end state or observation a file may hold (1.2 GB).
constexpr std::size_t kMaxRefinedRewards = 50'000'000;

// A refined reward entry: specific end state and/or observation (-1 = any).
struct RefinedReward {
  int next_state, observation;
  double value;
};

class Parser {
 public:
  Parser(std::string_view text, const std::string& name, std::vector<std::string>* warnings)
      : name_(name), tokens_(Tokenize(text)), warnings_(warnings) {}

  Pomdp Parse() {
    if (tokens_.empty()) Fail(1, "no model: the file is empty or holds only comments");
    ParsePreamble();
    ParseEntries();
    return Finish();
  }

 private:
  [[noreturn]] void Fail(int line, const std::string& message) const {
    throw InputError(name_ + ":" + std::to_string(line) + ": " + message);
  }
  [[noreturn]] void FailHere(const std::string& message) const {
    Fail(pos_ < tokens_.size() ? tokens_[pos_].line : LastLine(), message);
  }
  int LastLine() const { return tokens_.empty() ? 1 : tokens_.back().line; }
  bool AtEnd() const { return pos_ >= tokens_.size(); }
  std::string_view Peek(std::size_t ahead = 0) const {
    return pos_ + ahead < tokens_.size() ? tokens_[pos_ + ahead].text : std::string_view();
  }
  const Token& Next(const char* what) {
    if (AtEnd()) Fail(LastLine(), std::string("unexpected end of file, expected ") + what);
    return tokens_[pos_++];
  }
  void Expect(std::string_view text) {
    const Token& t = Next(std::string(text).c_str());
    if (t.text != text) {
      Fail(t.line, "expected '" + std::string(text) + "', got '" + ShownToken(t.text) + "'");
    }
  }
  double Number(const char* what) {
    const Token& t = Next(what);
    double v;
    if (!ToNumber(t.text, &v)) {
      Fail(t.line, std::string("expected ") + what + ", got '" + ShownToken(t.text) + "'");
    }
    return v;
  }
  double Probability(const char* what) {
    int line = AtEnd() ? LastLine() : tokens_[pos_].line;
    double v = Number(what);
    if (!(v >= 0 && v <= 1))
      Fail(line, std::string(what) + " " + FormatDouble(v) + " is not in [0, 1]");
    return v;
  }
  // A reward entry: finite and within Pomdp::kMaxRewardMagnitude, so values stay finite.
  double Reward(const char* what) {
    int line = AtEnd() ? LastLine() : tokens_[pos_].line;
    double v = Number(what);
    if (!std::isfinite(v)) Fail(line, "reward " + FormatDouble(v) + " is not finite");
    if (std::abs(v) > Pomdp::kMaxRewardMagnitude) {
      Fail(line, "reward " + FormatDouble(v) + " exceeds " +
                     FormatDouble(Pomdp::kMaxRewardMagnitude) + " in magnitude");
    }
    return v;
  }
  // The end of a name list: the next token starts a preamble item or an entry.
  bool AtItemStart() const {
    if (AtEnd()) return true;
    std::string_view t = Peek(), u = Peek(1);
    if (t == "start" && (u == ":" || u == "include" || u == "exclude")) return true;
    if (IsPreambleKeyword(t) && u == ":") return true;
    return (t == "T" || t == "O" || t == "R") && u == ":";
  }

  // states:, actions: or observations: as read: a count (names made once all sizes are
  // checked) or the names themselves.
  struct Declaration {
    std::vector<std::string> names;
    std::uint64_t count = 0;
    int line = 0;  // 0: not declared
    std::uint64_t size() const { return names.empty() ? count : names.size(); }
  };

  void ParseNames(Declaration* declaration, const char* what) {
    int line = tokens_[pos_ - 1].line;
    if (declaration->line != 0) Fail(line, std::string(what) + " declared twice");
    declaration->line = line;
    std::vector<std::string> list;
    while (!AtItemStart() && Peek(1) != ":") {
      if (Peek() == ":") FailHere(std::string("unexpected ':' in the list of ") + what);
      list.emplace_back(Next(what).text);
    }
    double number;
    if (list.empty()) Fail(line, std::string("expected a count or names of ") + what);
    if (list.size() == 1 && LooksLikeInteger(list[0])) {
      const std::string& text = list[0];
      if (text.front() == '-' && text.find_first_not_of("-0") != std::string::npos) {
        Fail(line, std::string("the number of ") + what + " must be positive, got " + text);
      }
      const std::string_view digits =
          std::string_view(text).substr(text.front() == '-' || text.front() == '+');
      std::uint64_t count = 0;
      auto [ptr, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), count);
      if (ec != std::errc() || ptr != digits.data() + digits.size() || count > kMaxCount) {
        Fail(line, std::string("the number of ") + what + " " + text + " is too large (at most " +
                       std::to_string(kMaxCount) + ")");
      }
      if (count == 0) Fail(line, std::string("the number of ") + what + " must be positive");
      declaration->count = count;
      return;
    }
    // "2.5" or "1e3" is a count gone wrong; names (even "inf") start with a letter.
    if (list.size() == 1 && !std::isalpha(static_cast<unsigned char>(list[0][0])) &&
        ToNumber(list[0], &number)) {
      Fail(line, std::string("the number of ") + what + " must be a whole number, got " + list[0]);
    }
    for (const auto& n : list) {
      if (n == "*") Fail(line, std::string("'*' (the wildcard) cannot name one of the ") + what);
    }
    if (list.size() > kMaxCount) {
      Fail(line, std::to_string(list.size()) + " " + what + " are too many (at most " +
                     std::to_string(kMaxCount) + ")");
    }
    std::unordered_map<std::string, int> seen;
    for (const auto& n : list) {
      if (seen.count(n)) Fail(line, std::string("duplicate name '") + n + "' in " + what);
      seen[n] = 1;
    }
    declaration->names = std::move(list);
  }

  // The names of a declaration: "0".."n-1" for a count.
  static std::vector<std::string> NamesOf(Declaration declaration) {
    if (!declaration.names.empty()) return std::move(declaration.names);
    std::vector<std::string> names;
    names.reserve(declaration.count);
    for (std::uint64_t i = 0; i < declaration.count; ++i) names.push_back(std::to_string(i));
    return names;
  }

  // T and O are held dense: refuse sizes whose tables would not fit before allocating them.
  void CheckTableSizes(const Declaration& states, const Declaration& actions,
                       const Declaration& observations) {
    const std::uint64_t S = states.size(), A = actions.size(), Z = observations.size();
    // Each size is at most kMaxCount (1e6), so the products fit in 64 bits.
    auto check = [&](std::uint64_t entries, const char* table, const char* product, int line) {
      if (entries > kMaxTableEntries) {
        Fail(line, std::string(table) + " would need " + product + " = " + std::to_string(entries) +
                       " entries (" + std::to_string(S) + " states, " + std::to_string(A) +
                       " actions, " + std::to_string(Z) + " observations), more than the " +
                       std::to_string(kMaxTableEntries) + " this parser holds");
      }
    };
    check(S * A * S, "T", "|S|*|A|*|S|", std::max(states.line, actions.line));
    check(S * A * Z, "O", "|S|*|A|*|O|", std::max({states.line, actions.line, observations.line}));
  }

  int StateIndex(const Token& t) const { return IndexOf(t, states_, state_index_, "state"); }
  int IndexOf(const Token& t, const std::vector<std::string>& names,
              const std::unordered_map<std::string_view, int>& index, const char* what) const {
    auto it = index.find(t.text);
    if (it != index.end()) return it->second;
    int i;
    if (ToIndex(t.text, &i) && i < static_cast<int>(names.size())) return i;
    Fail(t.line, std::string("unknown ") + what + " '" + std::string(t.text) + "'");
  }

  void ParsePreamble() {
    Declaration states, actions, observations;
    int values_line = 0;
    while (!AtEnd() && IsPreambleKeyword(Peek())) {
      const Token& key = Next("a keyword");
      if (key.text == "discount") {
        if (has_discount_) Fail(key.line, "discount declared twice");
        Expect(":");
        int line = AtEnd() ? LastLine() : tokens_[pos_].line;
        discount_ = Number("a discount factor");
        if (!(discount_ > 0 && discount_ <= 1)) Fail(line, "discount must be in (0, 1]");
        has_discount_ = true;
      } else if (key.text == "values") {
        if (values_line != 0) Fail(key.line, "values declared twice");
        values_line = key.line;
        Expect(":");
        const Token& v = Next("reward or cost");
        if (v.text == "reward") {
          cost_ = false;
        } else if (v.text == "cost") {
          cost_ = true;
        } else {
          Fail(v.line, "values must be 'reward' or 'cost', got '" + ShownToken(v.text) + "'");
        }
      } else if (key.text == "states") {
        Expect(":");
        ParseNames(&states, "states");
      } else if (key.text == "actions") {
        Expect(":");
        ParseNames(&actions, "actions");
      } else if (key.text == "observations") {
        Expect(":");
        ParseNames(&observations, "observations");
      } else {
        if (pending_start_ != std::string::npos) Fail(key.line, "start declared twice");
        start_line_ = key.line;
        pending_start_ = pos_;  // parsed once the states are known
        SkipStart();
      }
    }
    const int here = AtEnd() ? LastLine() : tokens_[pos_].line;
    if (states.line == 0) Fail(here, "missing 'states:'");
    if (actions.line == 0) Fail(here, "missing 'actions:'");
    if (observations.line == 0) Fail(here, "missing 'observations:'");
    if (!has_discount_) Fail(here, "missing 'discount:'");
    CheckTableSizes(states, actions, observations);
    states_ = NamesOf(std::move(states));
    actions_ = NamesOf(std::move(actions));
    observations_ = NamesOf(std::move(observations));
    for (std::size_t i = 0; i < states_.size(); ++i) state_index_[states_[i]] = static_cast<int>(i);
    for (std::size_t i = 0; i < actions_.size(); ++i)
      action_index_[actions_[i]] = static_cast<int>(i);
    for (std::size_t i = 0; i < observations_.size(); ++i) {
      observation_index_[observations_[i]] = static_cast<int>(i);
    }
    const std::size_t S = states_.size();
    initial_.assign(S, 1.0 / S);
    if (pending_start_ != std::string::npos) {
      std::size_t resume = pos_;
      pos_ = pending_start_;
      ParseStart();
      pos_ = resume;
    }
  }

  void SkipStart() {
    while (!AtItemStart()) ++pos_;
  }

  void ParseStart() {
    const std::size_t S = states_.size();
    std::string_view mode = Peek();
    if (mode == "include" || mode == "exclude") {
      ++pos_;
      Expect(":");
      std::vector<char> listed(S, 0);
      int count = 0;
      while (!AtItemStart()) {
        int s = StateIndex(Next("a state"));
        if (!listed[s]) ++count;
        listed[s] = 1;
      }
      bool include = mode == "include";
      int support = include ? count : static_cast<int>(S) - count;
      if (support == 0) Fail(start_line_, "start " + std::string(mode) + ": leaves no state");
      for (std::size_t s = 0; s < S; ++s)
        initial_[s] = (listed[s] != 0) == include ? 1.0 / support : 0.0;
      return;
    }
    Expect(":");
    std::vector<Token> items;
    while (!AtItemStart()) items.push_back(Next("a start distribution"));
    if (items.empty()) Fail(start_line_, "expected a start distribution");
    if (items.size() == 1 && items[0].text == "uniform") {
      initial_.assign(S, 1.0 / S);
      return;
    }
    double v;
    if (items.size() == S &&
        (S > 1 || items[0].text.find('.') != std::string_view::npos ||
         !state_index_.count(items[0].text)) &&
        ToNumber(items[0].text, &v)) {
      for (std::size_t s = 0; s < S; ++s) {
        if (!ToNumber(items[s].text, &initial_[s])) {
          Fail(items[s].line, "expected a probability, got '" + ShownToken(items[s].text) + "'");
        }
        if (!(initial_[s] >= 0 && initial_[s] <= 1)) {
          Fail(items[s].line,
               "start probability " + FormatDouble(initial_[s]) + " is not in [0, 1]");
        }
      }
      return;
    }
    if (items.size() == 1 && (state_index_.count(items[0].text) || !ToNumber(items[0].text, &v) ||
                              items[0].text.find_first_of(".eE") == std::string_view::npos)) {
      int s = StateIndex(items[0]);
      initial_.assign(S, 0.0);
      initial_[s] = 1;
      return;
    }
    Fail(items.back().line, "start: expected " + std::to_string(S) +
                                " probabilities, 'uniform' or a state, got " +
                                std::to_string(items.size()) + " items");
  }

  // Reads one index position: '*' (all) or a name/number.
  std::vector<int> Range(const std::vector<std::string>& names,
                         const std::unordered_map<std::string_view, int>& index, const char* what) {
    const Token& t = Next(what);
    std::vector<int> out;
    if (t.text == "*") {
      for (std::size_t i = 0; i < names.size(); ++i) out.push_back(static_cast<int>(i));
    } else {
      out.push_back(IndexOf(t, names, index, what));
    }
    return out;
  }
  bool MaybeColon() {
    if (Peek() == ":" && !AtItemStart()) {
      ++pos_;
      return true;
    }
    return false;
  }

  void ParseEntries() {
    const std::size_t S = states_.size(), A = actions_.size(), Z = observations_.size();
    transition_.assign(A, std::vector<double>(S * S, 0.0));
    observation_.assign(A, std::vector<double>(S * Z, 0.0));
    base_reward_.assign(A, std::vector<double>(S, 0.0));
    refined_reward_.assign(A * S, {});
    transition_line_.assign(A * S, 0);
    observation_line_.assign(A * S, 0);
    while (!AtEnd()) {
      const Token& key = Next("T:, O: or R:");
      if (key.text != "T" && key.text != "O" && key.text != "R") {
        if (IsPreambleKeyword(key.text))
          Fail(key.line, "'" + std::string(key.text) + "' after the first T/O/R entry");
        Fail(key.line, "expected T:, O: or R:, got '" + ShownToken(key.text) + "'");
      }
      Expect(":");
      if (key.text == "T") {
        ParseTransition(key.line);
      } else if (key.text == "O") {
        ParseObservation(key.line);
      } else {
        ParseReward();
      }
    }
  }

  // Reads `count` numbers (probabilities when `probability`) for a row or matrix.
  std::vector<double> Numbers(std::size_t count, bool probability, const char* what) {
    std::vector<double> out(count);
    for (std::size_t i = 0; i < count; ++i) {
      if (AtItemStart())
        FailHere("expected " + std::to_string(count) + " numbers for " + what + ", got " +
                 std::to_string(i));
      out[i] = probability ? Probability("a probability") : Reward("a reward");
    }
    return out;
  }

  void ParseTransition(int line) {
    const std::size_t S = states_.size();
    auto as = Range(actions_, action_index_, "action");
    if (MaybeColon()) {
      auto ss = Range(states_, state_index_, "state");
      for (int a : as)
        for (int s : ss) transition_line_[a * S + s] = line;
      if (MaybeColon()) {
        auto ns = Range(states_, state_index_, "state");
        double p = Probability("a probability");
        for (int a : as)
          for (int s : ss)
            for (int n : ns) transition_[a][s * S + n] = p;
        return;
      }
      std::vector<double> row;
      if (Peek() == "uniform") {
        ++pos_;
        row.assign(S, 1.0 / S);
      } else {
        row = Numbers(S, true, "a row of T");
      }
      for (int a : as)
        for (int s : ss) std::copy(row.begin(), row.end(), transition_[a].begin() + s * S);
      return;
    }
    std::vector<double> matrix;
    if (Peek() == "uniform") {
      ++pos_;
      matrix.assign(S * S, 1.0 / S);
    } else if (Peek() == "identity") {
      ++pos_;
      matrix.assign(S * S, 0.0);
      for (std::size_t s = 0; s < S; ++s) matrix[s * S + s] = 1;
    } else {
      matrix = Numbers(S * S, true, "a matrix of T");
    }
    for (int a : as) {
      transition_[a] = matrix;
      std::fill(transition_line_.begin() + a * S, transition_line_.begin() + (a + 1) * S, line);
    }
  }

  void ParseObservation(int line) {
    const std::size_t S = states_.size(), Z = observations_.size();
    auto as = Range(actions_, action_index_, "action");
    if (MaybeColon()) {
      auto ns = Range(states_, state_index_, "state");
      for (int a : as)
        for (int n : ns) observation_line_[a * S + n] = line;
      if (MaybeColon()) {
        auto zs = Range(observations_, observation_index_, "observation");
        double p = Probability("a probability");
        for (int a : as)
          for (int n : ns)
            for (int z : zs) observation_[a][n * Z + z] = p;
        return;
      }
      std::vector<double> row;
      if (Peek() == "uniform") {
        ++pos_;
        row.assign(Z, 1.0 / Z);
      } else {
        row = Numbers(Z, true, "a row of O");
      }
      for (int a : as)
        for (int n : ns) std::copy(row.begin(), row.end(), observation_[a].begin() + n * Z);
      return;
    }
    std::vector<double> matrix;
    if (Peek() == "uniform") {
      ++pos_;
      matrix.assign(S * Z, 1.0 / Z);
    } else {
      matrix = Numbers(S * Z, true, "a matrix of O");
    }
    for (int a : as) {
      observation_[a] = matrix;
      std::fill(observation_line_.begin() + a * S, observation_line_.begin() + (a + 1) * S, line);
    }
  }

  void SetReward(int a, int s, int next_state, int z, double value) {
    auto& refined = refined_reward_[a * states_.size() + s];
    if (next_state < 0 && z < 0) {
      base_reward_[a][s] = value;
      refined.clear();
    } else {
      // Each is kept until Finish() (24 bytes): bounded like the dense tables.
      if (++num_refined_ > kMaxRefinedRewards) {
        Fail(tokens_[pos_ - 1].line, "more than " + std::to_string(kMaxRefinedRewards) +
                                         " rewards specific to an end state or observation");
      }
      refined.push_back({next_state, z, value});
    }
  }

  void ParseReward() {
    const std::size_t S = states_.size(), Z = observations_.size();
    auto as = Range(actions_, action_index_, "action");
    if (!MaybeColon()) FailHere("R: needs at least the action and the start state");
    auto ss = Range(states_, state_index_, "state");
    if (MaybeColon()) {
      const Token& nt = Next("state");
      bool all_next = nt.text == "*";
      std::vector<int> ns;
      if (all_next) {
        for (std::size_t i = 0; i < S; ++i) ns.push_back(static_cast<int>(i));
      } else {
        ns.push_back(StateIndex(nt));
      }
      if (MaybeColon()) {
        const Token& zt = Next("observation");
        bool all_z = zt.text == "*";
        int z = all_z ? -1 : IndexOf(zt, observations_, observation_index_, "observation");
        double v = Reward("a reward");
        for (int a : as)
          for (int s : ss) {
            if (all_next) {
              SetReward(a, s, -1, z, v);
            } else {
              for (int n : ns) SetReward(a, s, n, z, v);
            }
          }
        return;
      }
      auto row = Numbers(Z, false, "a row of R");
      for (int a : as)
        for (int s : ss)
          for (int n : ns) {
            for (std::size_t z = 0; z < Z; ++z)
              SetReward(a, s, all_next ? -1 : n, static_cast<int>(z), row[z]);
          }
      return;
    }
    auto matrix = Numbers(S * Z, false, "a matrix of R");
    for (int a : as)
      for (int s : ss) {
        for (std::size_t n = 0; n < S; ++n) {
          for (std::size_t z = 0; z < Z; ++z) {
            SetReward(a, s, static_cast<int>(n), static_cast<int>(z), matrix[n * Z + z]);
          }
        }
      }
  }

  // Checks that a row sums to 1: within Pomdp::kTolerance it stays as written, within
  // kRowSumTolerance it is divided by its sum (counted for the warning), beyond it fails.
  template <typename Describe>
  void NormaliseRow(double* row, std::size_t size, int line, const Describe& describe) {
    double sum = 0;
    for (std::size_t i = 0; i < size; ++i) sum += row[i];
    const double off = std::abs(sum - 1);
    if (off <= Pomdp::kTolerance) return;
    const std::string where = line > 0 ? name_ + ":" + std::to_string(line) + ": " : name_ + ": ";
    const std::string what = describe();
    if (!(off <= kRowSumTolerance)) {
      throw InputError(where + what + " sums to " + FormatDouble(sum) + ", not 1" +
                       (line > 0 ? "" : " (no entry sets it)"));
    }
    for (std::size_t i = 0; i < size; ++i) row[i] /= sum;
    if (num_renormalised_++ == 0)
      first_renormalised_ = where + what + " sums to " + FormatDouble(sum);
  }

  void NormaliseRows() {
    const std::size_t S = states_.size(), A = actions_.size(), Z = observations_.size();
    for (std::size_t a = 0; a < A; ++a) {
      for (std::size_t s = 0; s < S; ++s) {
        NormaliseRow(&transition_[a][s * S], S, transition_line_[a * S + s],
                     [&] { return "T(action " + actions_[a] + ", state " + states_[s] + ", .)"; });
      }
      for (std::size_t s = 0; s < S; ++s) {
        NormaliseRow(&observation_[a][s * Z], Z, observation_line_[a * S + s],
                     [&] { return "O(action " + actions_[a] + ", state " + states_[s] + ", .)"; });
      }
    }
    NormaliseRow(initial_.data(), S, start_line_ > 0 ? start_line_ : 1,
                 [] { return std::string("the start distribution"); });
    if (num_renormalised_ > 0 && warnings_ != nullptr) {
      const bool one = num_renormalised_ == 1;
      warnings_->push_back(
          name_ + ": " + std::to_string(num_renormalised_) + (one ? " row" : " rows") +
          " of T, O or start summed to 1 only within " + FormatDouble(kRowSumTolerance) +
          (one ? " and was divided by its sum" : " and were divided by their sums") +
          " (the first: " + first_renormalised_ + ")");
    }
  }

  Pomdp Finish() {
    NormaliseRows();
    const std::size_t S = states_.size(), A = actions_.size(), Z = observations_.size();
    PomdpSpec spec;
    spec.states = states_;
    spec.actions = actions_;
    spec.observations = observations_;
    spec.discount = discount_;
    spec.initial_belief = initial_;
    spec.transitions.assign(A, std::vector<std::vector<Transition>>(S));
    spec.rewards.assign(A, std::vector<double>(S, 0.0));
    std::vector<double> table;  // R(a, s, s', z) of one (a, s) with many refined entries
    for (std::size_t a = 0; a < A; ++a) {
      for (std::size_t s = 0; s < S; ++s) {
        for (std::size_t n = 0; n < S; ++n) {
          double p = transition_[a][s * S + n];
          if (p != 0) spec.transitions[a][s].push_back({static_cast<int>(n), p});
        }
        const auto& refined = refined_reward_[a * S + s];
        double r = base_reward_[a][s];
        if (!refined.empty()) {
          // The last matching entry wins: scanned from the end for a few entries, applied in
          // order to a table for many (a matrix of R), which keeps this linear in the entries.
          const bool use_table = refined.size() > 16;
          if (use_table) {
            table.assign(S * Z, base_reward_[a][s]);
            for (const RefinedReward& e : refined) {
              for (std::size_t n = 0; n < S; ++n) {
                if (e.next_state >= 0 && e.next_state != static_cast<int>(n)) continue;
                if (e.observation >= 0) {
                  table[n * Z + e.observation] = e.value;
                } else {
                  std::fill(table.begin() + n * Z, table.begin() + (n + 1) * Z, e.value);
                }
              }
            }
          }
          r = 0;
          for (const Transition& t : spec.transitions[a][s]) {
            for (std::size_t z = 0; z < Z; ++z) {
              double po = observation_[a][t.state * Z + z];
              if (po == 0) continue;
              double v = base_reward_[a][s];
              if (use_table) {
                v = table[t.state * Z + z];
              } else {
                for (auto e = refined.rbegin(); e != refined.rend(); ++e) {
                  if ((e->next_state < 0 || e->next_state == t.state) &&
                      (e->observation < 0 || e->observation == static_cast<int>(z))) {
                    v = e->value;
                    break;
                  }
                }
              }
              r += t.probability * po * v;
            }
          }
        }
        spec.rewards[a][s] = cost_ ? -r : r;
      }
    }
    spec.observation_probabilities = std::move(observation_);
    try {
      return Pomdp(std::move(spec));
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(name_ + ": " + e.what());
    }
  }

  std::string name_;
  std::vector<Token> tokens_;
  std::size_t pos_ = 0;
  double discount_ = 0.95;
  bool has_discount_ = false;
  bool cost_ = false;
  std::vector<std::string> states_, actions_, observations_;
  std::unordered_map<std::string_view, int> state_index_, action_index_, observation_index_;
  std::size_t pending_start_ = std::string::npos;
  int start_line_ = 0;
  std::vector<double> initial_;
  std::vector<std::vector<double>> transition_, observation_, base_reward_;
  std::vector<std::vector<RefinedReward>> refined_reward_;
  std::vector<int> transition_line_,
      observation_line_;  // [a * S + s]: the entry that last set the row
  std::vector<std::string>* warnings_;
  int num_renormalised_ = 0;
  std::string first_renormalised_;
  std::size_t num_refined_ = 0;
};

}  // namespace

Pomdp ParsePomdp(std::string_view text, const std::string& name,
                 std::vector<std::string>* warnings) {
  // A UTF-8 byte order mark (some editors write one) would otherwise glue onto 'discount'.
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);
  return Parser(text, name, warnings).Parse();
}

Pomdp ReadPomdpFile(const std::filesystem::path& path, std::vector<std::string>* warnings) {
  std::string text = ReadInputFile(path);
  return ParsePomdp(text, path.string(), warnings);
}

void CheckInputFile(const std::filesystem::path& path) {
  std::error_code error;
  if (std::filesystem::is_directory(path, error))
    throw InputError(path.string() + ": is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open");
}

std::string ReadInputFile(const std::filesystem::path& path) {
  CheckInputFile(path);
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw InputError(path.string() + ": read failed");
  return buffer.str();
}

std::string FormatPomdp(const Pomdp& pomdp) {
  const int S = pomdp.num_states(), A = pomdp.num_actions(), Z = pomdp.num_observations();
  std::string out;
  out.reserve(64 * S * A);
  auto names = [&](const char* key, const std::vector<std::string>& list) {
    out += key;
    out += ':';
    bool numbered = true;  // names "0".."n-1" come from a count: write the count back
    for (std::size_t i = 0; i < list.size(); ++i)
      numbered = numbered && list[i] == std::to_string(i);
    if (numbered) {
      out += ' ' + std::to_string(list.size()) + '\n';
      return;
    }
    // Names the parser would split, take for a wildcard or a count cannot be written back.
    for (const auto& n : list) {
      if (n.empty() || n == "*" || n.find_first_of(" \t\r\n:#") != std::string::npos ||
          (list.size() == 1 && LooksLikeInteger(n))) {
        throw std::invalid_argument(std::string(key) + " name '" + n +
                                    "' cannot be written to a .pomdp file");
      }
    }
    for (const auto& n : list) {
      out += ' ';
      out += n;
    }
    out += '\n';
  };
  out += "# written by onral-plan\n";
  out += "discount: " + FormatDouble(pomdp.discount()) + "\nvalues: reward\n";
  names("states", pomdp.state_names());
  names("actions", pomdp.action_names());
  names("observations", pomdp.observation_names());
  out += "start:";
  for (double p : pomdp.initial_belief()) out += ' ' + FormatDouble(p);
  out += "\n\n";
  for (int a = 0; a < A; ++a) {
    const std::string& an = pomdp.action_name(a);
    for (int s = 0; s < S; ++s) {
      for (const Transition& t : pomdp.transitions(a, s)) {
        out += "T: " + an + " : " + pomdp.state_name(s) + " : " + pomdp.state_name(t.state) + ' ' +
               FormatDouble(t.probability) + '\n';
      }
    }
  }
  out += '\n';
  for (int a = 0; a < A; ++a) {
    const std::string& an = pomdp.action_name(a);
    for (int n = 0; n < S; ++n) {
      int nonzero = 0;
      for (int z = 0; z < Z; ++z) nonzero += pomdp.observation_probability(a, n, z) != 0;
      if (nonzero <= 3) {
        for (int z = 0; z < Z; ++z) {
          double p = pomdp.observation_probability(a, n, z);
          if (p == 0) continue;
          out += "O: " + an + " : " + pomdp.state_name(n) + " : " + pomdp.observation_name(z) +
                 ' ' + FormatDouble(p) + '\n';
        }
      } else {
        out += "O: " + an + " : " + pomdp.state_name(n) + '\n';
        for (int z = 0; z < Z; ++z) {
          if (z) out += ' ';
          out += FormatDouble(pomdp.observation_probability(a, n, z));
        }
        out += '\n';
      }
    }
  }
  out += '\n';
  for (int a = 0; a < A; ++a) {
    for (int s = 0; s < S; ++s) {
      double r = pomdp.reward(s, a);
      if (r == 0) continue;
      out += "R: " + pomdp.action_name(a) + " : " + pomdp.state_name(s) + " : * : * " +
             FormatDouble(r) + '\n';
    }
  }
  return out;
}

void WritePomdpFile(const std::filesystem::path& path, const Pomdp& pomdp) {
  WriteFileAtomically(path, FormatPomdp(pomdp));
}

}  // namespace onral::plan
