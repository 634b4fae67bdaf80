#include "json_text.hpp"

#include <algorithm>
#include <set>
#include <vector>

namespace ecompass::calibration {

namespace {

// Deepest nesting of arrays and objects in `text` (brackets inside strings do not count).
int nesting_depth(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (const char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
    } else if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

// A SAX pass that finds the first key given twice in one object: nlohmann::json keeps the last
// one, so the first would be ignored without a word (a hand-edited file with "field_uT" twice).
class DuplicateKeyFinder : public nlohmann::json_sax<nlohmann::json> {
 public:
  std::string duplicate;  // the first key given twice, empty when none

  bool null() override { return true; }
  bool boolean(bool) override { return true; }
  bool number_integer(number_integer_t) override { return true; }
  bool number_unsigned(number_unsigned_t) override { return true; }
  bool number_float(number_float_t, const string_t&) override { return true; }
  bool string(string_t&) override { return true; }
  bool binary(binary_t&) override { return true; }
  bool start_object(std::size_t) override {
    keys_.emplace_back();
    return true;
  }
  bool key(string_t& k) override {
    if (!keys_.back().insert(k).second) {
      duplicate = k;
      return false;  // stop: one is enough to refuse the file
    }
    return true;
  }
  bool end_object() override {
    keys_.pop_back();
    return true;
  }
  bool start_array(std::size_t) override { return true; }
  bool end_array() override { return true; }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    return false;  // the DOM parse reports it, with its position
  }

 private:
  std::vector<std::set<std::string>> keys_;
};

}  // namespace

Expected<nlohmann::json> parse_json_text(const std::string& text, int max_depth) {
  if (const int depth = nesting_depth(text); depth > max_depth) {
    return Unexpected("not valid here: arrays and objects nested " + std::to_string(depth) +
                      " deep (at most " + std::to_string(max_depth) + ")");
  }
  DuplicateKeyFinder finder;
  nlohmann::json::sax_parse(text, &finder);
  if (!finder.duplicate.empty())
    return Unexpected("not valid here: key \"" + finder.duplicate.substr(0, 40) +
                      "\" given twice in one object");
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    // what() is "[json.exception.parse_error.101] parse error at line L, column C: ..." (or
    // "[json.exception.out_of_range.406] number overflow parsing '1e999'").
    const std::string what = e.what();
    const auto at = what.find("] ");
    return Unexpected("not valid JSON: " + (at == std::string::npos ? what : what.substr(at + 2)));
  }
}

}  // namespace ecompass::calibration
