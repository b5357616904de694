#include "core/json_config.h"

#include <cmath>
#include <sstream>

#include "core/atomic_file.h"

namespace wsnerf {

const Json JsonObjectReader::kEmptyObject = Json::object();

JsonObjectReader::JsonObjectReader(const Json& object, std::string context)
    : object_(object), context_(std::move(context)) {
  WSNERF_USER_CHECK(object_.is_object(), context_, ": expected a JSON object, got ",
                    object_.type_name());
}

JsonObjectReader JsonObjectReader::Child(const std::string& key) {
  consumed_.insert(key);
  auto it = object_.find(key);
  if (it == object_.end()) return JsonObjectReader(kEmptyObject, context_ + "." + key);
  return JsonObjectReader(*it, context_ + "." + key);
}

void JsonObjectReader::Finish() const {
  std::string unknown;
  for (auto it = object_.begin(); it != object_.end(); ++it) {
    if (consumed_.count(it.key()) == 0) unknown += (unknown.empty() ? "'" : ", '") + it.key() + "'";
  }
  WSNERF_USER_CHECK(unknown.empty(), context_, ": unknown key(s) ", unknown);
}

void JsonObjectReader::TypeError(const std::string& key, const char* expected,
                                 const Json& v) const {
  throw UserError(context_ + "." + key + ": expected " + expected + ", got " + v.dump());
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key, bool* out) const {
  if (!v.is_boolean()) TypeError(key, "true or false", v);
  *out = v.get<bool>();
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key, int64_t* out) const {
  if (v.is_number_integer()) {
    *out = v.get<int64_t>();
  } else if (v.is_number_float() && std::isfinite(v.get<double>()) &&
             v.get<double>() == std::floor(v.get<double>()) && std::fabs(v.get<double>()) < 9e15) {
    *out = static_cast<int64_t>(v.get<double>());
  } else {
    TypeError(key, "an integer", v);
  }
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key, int* out) const {
  int64_t wide = 0;
  ReadValue(v, key, &wide);
  if (wide < INT32_MIN || wide > INT32_MAX) TypeError(key, "a 32-bit integer", v);
  *out = static_cast<int>(wide);
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key, double* out) const {
  if (!v.is_number() || !std::isfinite(v.get<double>())) TypeError(key, "a finite number", v);
  *out = v.get<double>();
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key, float* out) const {
  double wide = 0;
  ReadValue(v, key, &wide);
  *out = static_cast<float>(wide);
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key, std::string* out) const {
  if (!v.is_string()) TypeError(key, "a string", v);
  *out = v.get<std::string>();
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key,
                                 std::vector<double>* out) const {
  if (!v.is_array()) TypeError(key, "an array of numbers", v);
  out->clear();
  for (size_t i = 0; i < v.size(); ++i) {
    double x = 0;
    ReadValue(v[i], key + "[" + std::to_string(i) + "]", &x);
    out->push_back(x);
  }
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key,
                                 std::vector<int>* out) const {
  if (!v.is_array()) TypeError(key, "an array of integers", v);
  out->clear();
  for (size_t i = 0; i < v.size(); ++i) {
    int x = 0;
    ReadValue(v[i], key + "[" + std::to_string(i) + "]", &x);
    out->push_back(x);
  }
}

void JsonObjectReader::ReadValue(const Json& v, const std::string& key,
                                 std::vector<std::string>* out) const {
  if (!v.is_array()) TypeError(key, "an array of strings", v);
  out->clear();
  for (size_t i = 0; i < v.size(); ++i) {
    std::string x;
    ReadValue(v[i], key + "[" + std::to_string(i) + "]", &x);
    out->push_back(x);
  }
}

Json ReadJsonFile(const std::string& path) {
  const std::string text = ReadFileToString(path);
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    throw FileError(path, std::string("invalid JSON: ") + e.what());
  } catch (const Json::out_of_range& e) {
    // A number too large for a double (1e999): nlohmann reports it as out_of_range, not as a
    // parse error (found by core/json_config_fuzz.cc and datasets/scene_io_fuzz.cc).
    throw FileError(path, std::string("invalid JSON (a number is out of range): ") + e.what());
  }
}

void WriteJsonFile(const std::string& path, const Json& value) {
  WriteFileAtomic(path, value.dump(2) + "\n");
}

void ApplyOverride(Json* json, const std::string& assignment, bool allow_new) {
  const size_t eq = assignment.find('=');
  WSNERF_USER_CHECK(eq != std::string::npos && eq > 0, "--set '", assignment,
                    "': expected key=value");
  const std::string path = assignment.substr(0, eq);
  const std::string text = assignment.substr(eq + 1);
  Json value;
  try {
    value = Json::parse(text);
  } catch (const Json::parse_error&) {
    value = text;  // a bare word such as a method name
  } catch (const Json::out_of_range&) {
    throw UserError("--set '" + assignment + "': the number is out of range");
  }
  Json* node = json;
  std::stringstream keys(path);
  std::string key, walked;
  std::vector<std::string> parts;
  while (std::getline(keys, key, '.')) parts.push_back(key);
  for (size_t i = 0; i < parts.size(); ++i) {
    const std::string& part = parts[i];
    WSNERF_USER_CHECK(!part.empty(), "--set '", assignment, "': empty key component");
    WSNERF_USER_CHECK(node->is_object(), "--set '", assignment, "': '", walked,
                      "' is not an object");
    walked += (walked.empty() ? "" : ".") + part;
    if (!node->contains(part)) {
      WSNERF_USER_CHECK(allow_new, "--set '", assignment, "': unknown key '", walked, "'");
      (*node)[part] = i + 1 == parts.size() ? Json() : Json::object();
    }
    node = &(*node)[part];
  }
  if (!allow_new && !node->is_null()) {
    const bool both_numbers = node->is_number() && value.is_number();
    WSNERF_USER_CHECK(both_numbers || node->type() == value.type(), "--set '", assignment,
                      "': '", path, "' is ", node->type_name(), ", got ", value.type_name());
  }
  *node = value;
}

}  // namespace wsnerf
