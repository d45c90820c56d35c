#include "common/csv.h"

#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "common/format.h"

namespace onral {

std::string_view Trim(std::string_view text) {
  std::size_t begin = 0, end = text.size();
  while (begin < end && (text[begin] == ' ' || text[begin] == '\t' || text[begin] == '\r')) ++begin;
  while (end > begin && (text[end - 1] == ' ' || text[end - 1] == '\t' || text[end - 1] == '\r'))
    --end;
  return text.substr(begin, end - begin);
}

bool ParseDouble(std::string_view text, double* value) {
  text = Trim(text);
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  auto result = std::from_chars(text.data(), text.data() + text.size(), *value);
  return result.ec == std::errc() && result.ptr == text.data() + text.size();
}

std::string CsvEscape(std::string_view field) {
  if (field.find_first_of(",\"\n\r") == std::string_view::npos) return std::string(field);
  std::string out = "\"";
  for (char c : field) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

CsvReader::CsvReader(std::string text, std::string name, char delimiter)
    : text_(std::move(text)), name_(std::move(name)), delimiter_(delimiter) {}

CsvReader CsvReader::FromFile(const std::filesystem::path& path, char delimiter) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string() + ": cannot open for reading");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return CsvReader(buffer.str(), path.string(), delimiter);
}

CsvReader CsvReader::FromString(std::string text, std::string name, char delimiter) {
  return CsvReader(std::move(text), std::move(name), delimiter);
}

bool CsvReader::Next() {
  fields_.clear();
  unquoted_.clear();
  const std::size_t n = text_.size();
  // Skip blank lines.
  while (position_ < n) {
    std::size_t end = text_.find('\n', position_);
    if (end == std::string::npos) end = n;
    if (!Trim(std::string_view(text_).substr(position_, end - position_)).empty()) break;
    position_ = end + 1;
    ++next_line_;
  }
  if (position_ >= n) return false;
  line_ = next_line_;
  std::size_t i = position_;
  while (true) {
    if (i < n && text_[i] == '"') {
      std::string value;
      ++i;
      while (true) {
        if (i >= n) {
          position_ = n;
          Fail("unterminated quoted field");
        }
        if (text_[i] == '"') {
          if (i + 1 < n && text_[i + 1] == '"') {
            value += '"';
            i += 2;
            continue;
          }
          ++i;
          break;
        }
        if (text_[i] == '\n') ++next_line_;
        value += text_[i++];
      }
      // Anything between the closing quote and the delimiter is kept (rare, lenient).
      std::size_t start = i;
      while (i < n && text_[i] != delimiter_ && text_[i] != '\n') ++i;
      std::string_view rest = std::string_view(text_).substr(start, i - start);
      if (!rest.empty() && rest.back() == '\r') rest.remove_suffix(1);
      value += rest;
      unquoted_.push_back(std::move(value));
      fields_.push_back(unquoted_.back());
    } else {
      std::size_t start = i;
      while (i < n && text_[i] != delimiter_ && text_[i] != '\n') ++i;
      std::string_view field = std::string_view(text_).substr(start, i - start);
      if (!field.empty() && field.back() == '\r' && (i >= n || text_[i] == '\n'))
        field.remove_suffix(1);
      fields_.push_back(field);
    }
    if (i < n && text_[i] == delimiter_) {
      ++i;
      continue;
    }
    break;
  }
  position_ = (i < n) ? i + 1 : n;
  ++next_line_;
  return true;
}

double CsvReader::Number(std::size_t i, std::string_view what) const {
  if (i >= fields_.size()) {
    Fail("field " + std::string(what) + " (column " + std::to_string(i + 1) + ") is missing");
  }
  double value = 0;
  if (!ParseDouble(fields_[i], &value)) {
    Fail("field " + std::string(what) + " (column " + std::to_string(i + 1) +
         "): expected a number, got '" + ShownToken(fields_[i]) + "'");
  }
  return value;
}

long CsvReader::Integer(std::size_t i, std::string_view what) const {
  double value = Number(i, what);
  if (value != std::floor(value)) {
    Fail("field " + std::string(what) + " (column " + std::to_string(i + 1) +
         "): expected an integer, got '" + ShownToken(fields_[i]) + "'");
  }
  // Converting a double outside long's range (or infinite) is undefined behaviour.
  constexpr double kLimit = -static_cast<double>(std::numeric_limits<long>::min());  // 2^63, exact
  if (!(value >= -kLimit && value < kLimit)) {
    Fail("field " + std::string(what) + " (column " + std::to_string(i + 1) +
         "): integer out of range, got '" + ShownToken(fields_[i]) + "'");
  }
  return static_cast<long>(value);
}

void CsvReader::Fail(std::string_view message) const {
  throw InputError(name_ + ":" + std::to_string(line_) + ": " + std::string(message));
}

}  // namespace onral
