#pragma once
// JSON configs for XxxOptions structs: typed reads, unknown keys and wrong types are errors that
// name the key; and `--set a.b=value` overrides.

#include <nlohmann/json.hpp>

#include <set>
#include <string>
#include <vector>

#include "core/error.h"

namespace wsnerf {

using Json = nlohmann::json;

// Reads the fields of one JSON object. Every key present must be read (or Skip()ped) before
// Finish(), which throws UserError listing the unknown keys. Types are checked strictly
// (an integer field rejects 1.5, a bool rejects 1, a number rejects NaN written as a string).
class JsonObjectReader {
 public:
  // context names the file and position for error messages, e.g. "config.json: trainer".
  JsonObjectReader(const Json& object, std::string context);

  template <typename T>
  void Read(const std::string& key, T* value) {
    consumed_.insert(key);
    auto it = object_.find(key);
    if (it == object_.end()) return;
    ReadValue(*it, key, value);
  }
  template <typename T>
  void Require(const std::string& key, T* value) {
    WSNERF_USER_CHECK(object_.contains(key), context_, ": missing required key '", key, "'");
    Read(key, value);
  }
  // Nested object: returns a reader for it (empty object when absent).
  JsonObjectReader Child(const std::string& key);
  bool Has(const std::string& key) const { return object_.contains(key); }
  void Skip(const std::string& key) { consumed_.insert(key); }
  void Finish() const;
  const std::string& context() const { return context_; }

 private:
  void ReadValue(const Json& v, const std::string& key, bool* out) const;
  void ReadValue(const Json& v, const std::string& key, int* out) const;
  void ReadValue(const Json& v, const std::string& key, int64_t* out) const;
  void ReadValue(const Json& v, const std::string& key, double* out) const;
  void ReadValue(const Json& v, const std::string& key, float* out) const;
  void ReadValue(const Json& v, const std::string& key, std::string* out) const;
  void ReadValue(const Json& v, const std::string& key, std::vector<double>* out) const;
  void ReadValue(const Json& v, const std::string& key, std::vector<int>* out) const;
  void ReadValue(const Json& v, const std::string& key, std::vector<std::string>* out) const;
  [[noreturn]] void TypeError(const std::string& key, const char* expected, const Json& v) const;

  const Json& object_;
  std::string context_;
  std::set<std::string> consumed_;
  static const Json kEmptyObject;
};

// Parses a JSON file; a missing file or a syntax error throws FileError with the position.
Json ReadJsonFile(const std::string& path);
// Writes pretty JSON atomically.
void WriteJsonFile(const std::string& path, const Json& value);

// Applies "a.b.c=value" to a JSON object: value is parsed as JSON when it parses (numbers,
// true/false, arrays, objects, quoted strings) and taken as a plain string otherwise. The path
// must exist in `json` unless allow_new is true; otherwise UserError names the key.
void ApplyOverride(Json* json, const std::string& assignment, bool allow_new = false);

}  // namespace wsnerf
