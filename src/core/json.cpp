#include "fluidbed/core/json.hpp"

#include <cmath>
#include <cstdio>
#include <cstring>

namespace fb::json {

Value Value::array(std::initializer_list<Value> items) {
  Value v;
  v.type_ = Type::Array;
  v.items_.assign(items.begin(), items.end());
  return v;
}

Value Value::object() {
  Value v;
  v.type_ = Type::Object;
  return v;
}

Value &Value::set(std::string key, Value v) {
  if (type_ == Type::Null) type_ = Type::Object; // a default-constructed value becomes an object on first use
  for (auto &f : fields_)
    if (f.first == key) {
      f.second = std::move(v);
      return *this;
    }
  fields_.emplace_back(std::move(key), std::move(v));
  return *this;
}

Value &Value::push(Value v) {
  if (type_ == Type::Null) type_ = Type::Array;
  items_.push_back(std::move(v));
  return *this;
}

std::string quote(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 2);
  out += '"';
  for (unsigned char c : s) {
    switch (c) {
    case '"': out += "\\\""; break;
    case '\\': out += "\\\\"; break;
    case '\b': out += "\\b"; break;
    case '\f': out += "\\f"; break;
    case '\n': out += "\\n"; break;
    case '\r': out += "\\r"; break;
    case '\t': out += "\\t"; break;
    default:
      if (c < 0x20) {
        char b[8];
        std::snprintf(b, sizeof b, "\\u%04x", c);
        out += b;
      } else out += (char)c;
    }
  }
  out += '"';
  return out;
}

namespace {
void newline(std::string &out, int indent, int level) {
  if (indent <= 0) return;
  out += '\n';
  out.append((size_t)indent * level, ' ');
}
} // namespace

void Value::write(std::string &out, int indent, int level) const {
  switch (type_) {
  case Type::Null: out += "null"; break;
  case Type::Bool: out += b_ ? "true" : "false"; break;
  case Type::Int: out += std::to_string(i_); break;
  case Type::Real: {
    if (!std::isfinite(d_)) {
      out += "null";
      break;
    }
    char b[32];
    std::snprintf(b, sizeof b, "%.17g", d_);
    out += b;
    // a real stays a real for the reader ("3.0", "-0.0"): a parser would take "3" for an integer
    if (!std::strpbrk(b, ".eE")) out += ".0";
    break;
  }
  case Type::String: out += quote(s_); break;
  case Type::Array:
    if (items_.empty()) {
      out += "[]";
      break;
    }
    out += '[';
    for (size_t i = 0; i < items_.size(); ++i) {
      if (i) out += ',';
      newline(out, indent, level + 1);
      items_[i].write(out, indent, level + 1);
    }
    newline(out, indent, level);
    out += ']';
    break;
  case Type::Object:
    if (fields_.empty()) {
      out += "{}";
      break;
    }
    out += '{';
    for (size_t i = 0; i < fields_.size(); ++i) {
      if (i) out += ',';
      newline(out, indent, level + 1);
      out += quote(fields_[i].first);
      out += indent > 0 ? ": " : ":";
      fields_[i].second.write(out, indent, level + 1);
    }
    newline(out, indent, level);
    out += '}';
    break;
  }
}

std::string Value::dump(int indent) const {
  std::string out;
  write(out, indent, 0);
  if (indent > 0) out += '\n';
  return out;
}

} // namespace fb::json
