// Line and token scanning over text held in memory, with line numbers for
// error messages. Numbers are parsed with std::from_chars: locale-independent
// and strict (the whole token must be the number).
#pragma once

#include <charconv>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace pathkd::io {

/// Splits text into lines ("\n" or "\r\n"), counting from line 1.
class LineReader {
 public:
  explicit LineReader(std::string_view text) : text_(text) {}

  /// The next line without its terminator; false at the end of the text.
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const size_t end = text_.find('\n', pos_);
    const size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = stop == text_.size() ? stop : stop + 1;
    ++line_number_;
    return true;
  }
  /// Number of the line last returned by next() (1-based).
  uint64_t line_number() const { return line_number_; }
  /// Offset of the first byte not yet returned.
  size_t position() const { return pos_; }

 private:
  std::string_view text_;
  size_t pos_ = 0;
  uint64_t line_number_ = 0;
};

inline bool is_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\f' || c == '\v';
}

/// Splits one line into whitespace-separated tokens.
class Tokens {
 public:
  explicit Tokens(std::string_view line) : line_(line) {}

  /// The next token; false when none is left.
  bool next(std::string_view& token) {
    while (pos_ < line_.size() && is_space(line_[pos_])) ++pos_;
    if (pos_ >= line_.size()) return false;
    const size_t start = pos_;
    while (pos_ < line_.size() && !is_space(line_[pos_])) ++pos_;
    token = line_.substr(start, pos_ - start);
    return true;
  }
  /// The text not yet tokenized.
  std::string_view rest() const { return line_.substr(pos_); }

 private:
  std::string_view line_;
  size_t pos_ = 0;
};

/// The line with everything from `marker` on removed.
inline std::string_view strip_comment(std::string_view line, char marker = '#') {
  const size_t at = line.find(marker);
  return at == std::string_view::npos ? line : line.substr(0, at);
}

/// The token as a number of type T, if all of it is one (a leading '+' is accepted).
template <class T>
std::optional<T> parse_number(std::string_view token) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  T value = 0;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec != std::errc() || end != token.data() + token.size() || token.empty()) {
    return std::nullopt;
  }
  return value;
}

/// The token as a double, if all of it is one.
inline std::optional<double> parse_double(std::string_view token) {
  return parse_number<double>(token);
}

/// The token as a signed 64-bit integer, if all of it is one.
inline std::optional<int64_t> parse_int(std::string_view token) {
  return parse_number<int64_t>(token);
}

/// "line N" for messages.
inline std::string line_where(uint64_t line_number) {
  return "line " + std::to_string(line_number);
}

/// A token quoted for a message, shortened so that binary garbage stays readable.
std::string quote_token(std::string_view token);

}  // namespace pathkd::io
