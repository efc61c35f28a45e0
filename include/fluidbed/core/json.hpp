#pragma once
// A small JSON document builder and writer (RFC 8259), for the machine-readable results a run leaves beside its
// log (run/run_summary.hpp). No parser: the readers are the Python tools and tests, which use Python's json.
//
// Numbers are written with 17 significant digits, so a double read back by any conforming parser is the same
// double, and always with a '.' or an exponent, so that it is read back as a real (3.0, not the integer 3); a
// non-finite number (JSON has none) is written as null. Object keys keep their insertion order.
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace fb::json {

class Value {
public:
  enum class Type { Null, Bool, Int, Real, String, Array, Object };

  Value() = default; // null
  Value(std::nullptr_t) {}
  Value(bool b) : type_(Type::Bool), b_(b) {}
  Value(int i) : type_(Type::Int), i_(i) {}
  Value(long i) : type_(Type::Int), i_(i) {}
  Value(long long i) : type_(Type::Int), i_(i) {}
  Value(unsigned long i) : type_(Type::Int), i_((int64_t)i) {}
  Value(double d) : type_(Type::Real), d_(d) {}
  Value(const char *s) : type_(Type::String), s_(s) {}
  Value(std::string s) : type_(Type::String), s_(std::move(s)) {}
  Value(std::string_view s) : type_(Type::String), s_(s) {}

  static Value array(std::initializer_list<Value> items = {});
  static Value object();

  // Object: appends key -> v (a repeated key is replaced in place, keeping its position). Returns *this.
  Value &set(std::string key, Value v);
  // Array: appends v. Returns *this.
  Value &push(Value v);

  Type type() const { return type_; }
  // The serialised text: indent > 0 pretty-prints with that many spaces per level, 0 writes one line.
  std::string dump(int indent = 2) const;

private:
  void write(std::string &out, int indent, int level) const;
  Type type_ = Type::Null;
  bool b_ = false;
  int64_t i_ = 0;
  double d_ = 0;
  std::string s_;
  std::vector<Value> items_;                          // array
  std::vector<std::pair<std::string, Value>> fields_; // object
};

// A string as a JSON string literal, quotes included (", \ and the control characters escaped; other bytes,
// UTF-8 included, pass unchanged).
std::string quote(std::string_view s);

} // namespace fb::json
