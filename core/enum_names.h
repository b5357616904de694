#pragma once
// Names of enumerations in configs, results and on the command line. Each enum lists its names
// once, beside its declaration, with WSNERF_ENUM_NAMES: that is nlohmann's
// NLOHMANN_JSON_SERIALIZE_ENUM (to_json / from_json) plus a table the checked lookups below read.
// The checks matter because nlohmann's from_json maps an unknown name silently to the first
// entry; ParseEnum instead throws a UserError that names the key and lists the known names.
// Several names may map to one value (aliases); the first is the one written.

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/error.h"

// Use at namespace scope, in the enum's own namespace (the lookups find the table by ADL):
//   WSNERF_ENUM_NAMES(ColorSpace, {{ColorSpace::kSrgb, "srgb"}, {ColorSpace::kLinear, "linear"}})
#define WSNERF_ENUM_NAMES(ENUM_TYPE, ...)                                                      \
  NLOHMANN_JSON_SERIALIZE_ENUM(ENUM_TYPE, __VA_ARGS__)                                         \
  inline const std::vector<std::pair<ENUM_TYPE, const char*>>& WsnerfEnumNameTable(ENUM_TYPE) { \
    static const std::vector<std::pair<ENUM_TYPE, const char*>> table = __VA_ARGS__;           \
    return table;                                                                              \
  }

namespace wsnerf {

template <typename E>
const std::vector<std::pair<E, const char*>>& EnumNameTable() {
  return WsnerfEnumNameTable(E{});
}

// "a, b, c": the known names, for messages and --help texts.
template <typename E>
std::string EnumNameList() {
  std::string out;
  for (const auto& [value, name] : EnumNameTable<E>()) {
    (void)value;
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

template <typename E>
std::optional<E> FindEnum(const std::string& name) {
  for (const auto& [value, known] : EnumNameTable<E>()) {
    if (name == known) return value;
  }
  return std::nullopt;
}

// The value named `name`; UserError "KEY: unknown name 'x' (known: a, b)" for anything else.
template <typename E>
E ParseEnum(const std::string& name, const std::string& key) {
  if (std::optional<E> value = FindEnum<E>(name)) return *value;
  throw UserError(key + ": unknown name '" + name + "' (known: " + EnumNameList<E>() + ")");
}

// The name written for a value (the first of its names).
template <typename E>
const char* EnumName(E value) {
  for (const auto& [known, name] : EnumNameTable<E>()) {
    if (known == value) return name;
  }
  WSNERF_CHECK(false, "enum value ", static_cast<int>(value), " has no name");
  return "";
}

}  // namespace wsnerf
