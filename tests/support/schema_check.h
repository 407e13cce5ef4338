// A small JSON Schema checker for the tests: validates a JSON value against
// the schemas in proto/schemas/. It supports the keywords those files use
// (type, enum, const, required, properties, additionalProperties: false,
// items, minItems, maxItems, minimum, maximum, exclusiveMinimum, minLength,
// pattern, anyOf, and $ref to "#/$defs/..." or "<file>#/$defs/...") and
// fails on any other keyword, so a schema cannot silently go unchecked.
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <string>

namespace mocapnet::server::testing {

class SchemaChecker {
 public:
  explicit SchemaChecker(std::string directory) : directory_(std::move(directory)) {}

  // "" when `value` matches schema file `file`, else the first mismatch with its JSON pointer.
  std::string Check(const nlohmann::json& value, const std::string& file) { return Match(value, Load(file), file, ""); }

 private:
  const nlohmann::json& Load(const std::string& file) {
    auto it = files_.find(file);
    if (it == files_.end()) {
      std::ifstream in(directory_ + "/" + file);
      it = files_.emplace(file, nlohmann::json::parse(in)).first;
    }
    return it->second;
  }

  const nlohmann::json& Resolve(const std::string& ref, std::string* file) {
    const size_t hash = ref.find('#');
    if (hash != 0) *file = ref.substr(0, hash);
    const nlohmann::json& root = Load(*file);
    if (hash == std::string::npos) return root;
    return root.at(nlohmann::json::json_pointer(ref.substr(hash + 1)));
  }

  static bool HasType(const nlohmann::json& v, const std::string& type) {
    if (type == "object") return v.is_object();
    if (type == "array") return v.is_array();
    if (type == "string") return v.is_string();
    if (type == "number") return v.is_number();
    if (type == "integer") return v.is_number_integer() || (v.is_number() && v.get<double>() == std::floor(v.get<double>()));
    if (type == "boolean") return v.is_boolean();
    if (type == "null") return v.is_null();
    return false;
  }

  std::string Match(const nlohmann::json& v, const nlohmann::json& schema, std::string file, const std::string& at) {
    static const std::set<std::string> kKnown = {
        "$schema", "$id", "title", "description", "default", "$defs", "type", "enum", "const", "required",
        "properties", "additionalProperties", "items", "minItems", "maxItems", "minimum", "maximum",
        "exclusiveMinimum", "minLength", "pattern", "anyOf", "$ref"};
    const std::string where = at.empty() ? "/" : at;
    for (const auto& [key, unused] : schema.items()) {
      if (!kKnown.count(key)) return file + ": unsupported keyword " + key;
    }
    if (schema.contains("$ref")) {
      const nlohmann::json& target = Resolve(schema["$ref"], &file);
      if (std::string e = Match(v, target, file, at); !e.empty()) return e;
    }
    if (schema.contains("type") && !HasType(v, schema["type"])) {
      return where + ": expected " + schema["type"].get<std::string>() + ", got " + v.dump().substr(0, 60);
    }
    if (schema.contains("enum") && std::find(schema["enum"].begin(), schema["enum"].end(), v) == schema["enum"].end()) {
      return where + ": " + v.dump().substr(0, 60) + " is not one of " + schema["enum"].dump();
    }
    if (schema.contains("const") && v != schema["const"]) return where + ": expected " + schema["const"].dump();
    if (v.is_number()) {
      const double d = v.get<double>();
      if (schema.contains("minimum") && d < schema["minimum"].get<double>()) return where + ": below minimum";
      if (schema.contains("maximum") && d > schema["maximum"].get<double>()) return where + ": above maximum";
      if (schema.contains("exclusiveMinimum") && d <= schema["exclusiveMinimum"].get<double>()) return where + ": too small";
    }
    if (v.is_string()) {
      const std::string s = v.get<std::string>();
      if (schema.contains("minLength") && s.size() < schema["minLength"].get<size_t>()) return where + ": too short";
      if (schema.contains("pattern") && !std::regex_search(s, std::regex(schema["pattern"].get<std::string>()))) {
        return where + ": does not match " + schema["pattern"].get<std::string>();
      }
    }
    if (v.is_array()) {
      if (schema.contains("minItems") && v.size() < schema["minItems"].get<size_t>()) return where + ": too few items";
      if (schema.contains("maxItems") && v.size() > schema["maxItems"].get<size_t>()) return where + ": too many items";
      if (schema.contains("items")) {
        for (size_t i = 0; i < v.size(); ++i) {
          if (std::string e = Match(v[i], schema["items"], file, at + "/" + std::to_string(i)); !e.empty()) return e;
        }
      }
    }
    if (v.is_object()) {
      for (const auto& key : schema.value("required", nlohmann::json::array())) {
        if (!v.contains(key.get<std::string>())) return where + ": missing " + key.get<std::string>();
      }
      const nlohmann::json properties = schema.value("properties", nlohmann::json::object());
      for (const auto& [key, value] : v.items()) {
        if (properties.contains(key)) {
          if (std::string e = Match(value, properties[key], file, at + "/" + key); !e.empty()) return e;
        } else if (schema.contains("additionalProperties") && !schema["additionalProperties"].get<bool>()) {
          return where + ": unexpected member " + key;
        }
      }
    }
    if (schema.contains("anyOf")) {
      std::string first;
      for (const auto& option : schema["anyOf"]) {
        std::string e = Match(v, option, file, at);
        if (e.empty()) return "";
        if (first.empty()) first = e;
      }
      return where + ": matches none of anyOf (first: " + first + ")";
    }
    return "";
  }

  std::string directory_;
  std::map<std::string, nlohmann::json> files_;
};

}  // namespace mocapnet::server::testing
