#pragma once

#include <deque>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace onral {

/// Bad input in a file: the message starts with `file:line:` so a person can open the spot.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Reads delimiter-separated text one record at a time, keeping the line number of each
/// record for error messages. Handles double-quoted fields ("" escapes a quote), CRLF line
/// ends, and skips blank lines. Fields are views into the reader's buffer, valid until Next().
class CsvReader {
 public:
  /// @throws InputError if the file cannot be read.
  static CsvReader FromFile(const std::filesystem::path& path, char delimiter = ',');
  /// Reads from text in memory; `name` stands for the file name in messages.
  static CsvReader FromString(std::string text, std::string name, char delimiter = ',');

  /// Advances to the next record; false at the end of the input.
  bool Next();

  int line() const { return line_; }
  std::size_t size() const { return fields_.size(); }
  std::string_view field(std::size_t i) const { return fields_.at(i); }
  const std::vector<std::string_view>& fields() const { return fields_; }
  const std::string& name() const { return name_; }

  /// Field i as a number (surrounding spaces allowed). `what` names the field in the error:
  /// "look_color.txt:17: field f3 (column 5): expected a number, got 'abc'".
  double Number(std::size_t i, std::string_view what) const;
  long Integer(std::size_t i, std::string_view what) const;

  /// Throws InputError("<name>:<line>: <message>").
  [[noreturn]] void Fail(std::string_view message) const;

 private:
  CsvReader(std::string text, std::string name, char delimiter);

  std::string text_;
  std::string name_;
  char delimiter_;
  std::size_t position_ = 0;
  int line_ = 0;
  int next_line_ = 1;
  std::vector<std::string_view> fields_;
  std::deque<std::string> unquoted_;  // unescaped quoted fields; deque keeps views valid
};

/// Strips leading and trailing spaces, tabs and carriage returns.
std::string_view Trim(std::string_view text);

/// Parses a whole string as a double (surrounding spaces allowed); false if it is not one.
bool ParseDouble(std::string_view text, double* value);

/// Quotes a field for CSV output when it holds a delimiter, quote or line break.
std::string CsvEscape(std::string_view field);

}  // namespace onral
