#include "baselines_adapters/adapter_spec.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#include "core/atomic_file.h"
#include "core/sha256.h"

namespace wsnerf {
namespace fs = std::filesystem;

std::string AdapterLayoutName(AdapterLayout layout) {
  return EnumName(layout);
}

AdapterLayout ParseAdapterLayout(const std::string& name) {
  return ParseEnum<AdapterLayout>(name, "adapter layout");
}

void AdapterSpec::Check() const {
  const std::string where = path.empty() ? "adapter spec" : path;
  WSNERF_USER_CHECK(!name.empty() && name.find_first_of("/: ") == std::string::npos, where,
                    ": 'name' must be a non-empty word without '/', ':' or spaces");
  WSNERF_USER_CHECK(!command.empty(), where, ": 'command' needs at least one step");
  WSNERF_USER_CHECK(!render_dirs.empty(), where, ": 'renders.dirs' needs at least one folder");
  WSNERF_USER_CHECK(!render_file.empty(), where, ": 'renders.file' is empty");
  WSNERF_USER_CHECK(config.empty() || !config_file.empty(), where,
                    ": 'config' lines need a 'config_file' name");
  for (const char* builtin : {"repo", "python", "data", "out", "config", "adapters", "scene",
                              "dataset", "seed", "hold"}) {
    WSNERF_USER_CHECK(variables.count(builtin) == 0, where, ": variable '", builtin,
                      "' is built in and cannot be redefined");
  }
}

std::string DefaultAdapterSpecDir() {
  if (const char* env = std::getenv("WSNERF_ADAPTERS"); env != nullptr && *env != '\0') return env;
#ifdef WSNERF_ADAPTERS_SOURCE_DIR
  return WSNERF_ADAPTERS_SOURCE_DIR;
#else
  return "baselines_adapters";
#endif
}

AdapterSpec ReadAdapterSpec(const std::string& path) {
  const std::string bytes = ReadFileToString(path);
  Json j;
  try {
    j = Json::parse(bytes);
  } catch (const Json::parse_error& e) {
    throw FileError(path, std::string("not valid JSON: ") + e.what());
  }
  AdapterSpec spec;
  spec.path = fs::absolute(path).lexically_normal().string();
  spec.sha256 = Sha256Hex(bytes);
  JsonObjectReader r(j, path);
  r.Require("name", &spec.name);
  r.Read("title", &spec.title);
  if (j.contains("paper")) {
    WSNERF_FILE_CHECK(j["paper"].is_object(), path, "'paper' must be an object");
    spec.paper = j["paper"];
  }
  r.Skip("paper");
  r.Read("repository", &spec.repository);
  r.Read("checked_commit", &spec.checked_commit);
  r.Read("default_repo", &spec.default_repo);
  r.Read("environment", &spec.environment);
  if (j.contains("cpu")) {
    WSNERF_FILE_CHECK(j["cpu"].is_object(), path,
                      "'cpu' must be an object {\"runs\": true, \"how\": ...} or {\"runs\": false, \"why\": ...}");
    JsonObjectReader cpu(j["cpu"], path + ": cpu");
    bool runs = false;
    cpu.Require("runs", &runs);
    cpu.Require(runs ? "how" : "why", &spec.cpu_note);
    cpu.Finish();
    spec.cpu = runs ? AdapterSpec::Cpu::kRuns : AdapterSpec::Cpu::kNeedsCuda;
  }
  r.Skip("cpu");
  std::string layout;
  r.Require("layout", &layout);
  try {
    spec.layout = ParseAdapterLayout(layout);
  } catch (const UserError& e) {
    throw FileError(path, e.what());
  }
  r.Read("loader", &spec.loader);
  if (j.contains("variables")) {
    WSNERF_FILE_CHECK(j["variables"].is_object(), path, "'variables' must be an object of strings");
    for (auto it = j["variables"].begin(); it != j["variables"].end(); ++it) {
      WSNERF_FILE_CHECK(it.value().is_string(), path, "variables.", it.key(), " must be a string");
      spec.variables[it.key()] = it.value().get<std::string>();
    }
  }
  r.Skip("variables");
  r.Read("config_file", &spec.config_file);
  r.Read("config", &spec.config);
  r.Require("command", &spec.command);
  WSNERF_FILE_CHECK(j.contains("renders") && j["renders"].is_object(), path,
                    "'renders' must be an object {\"dirs\": [...], \"file\": \"...\"}");
  {
    JsonObjectReader renders(j["renders"], path + ": renders");
    renders.Require("dirs", &spec.render_dirs);
    renders.Require("file", &spec.render_file);
    renders.Finish();
  }
  r.Skip("renders");
  r.Read("paper_row", &spec.paper_row);
  if (j.contains("paper_numbers")) spec.paper_numbers = j["paper_numbers"];
  r.Skip("paper_numbers");
  r.Finish();
  try {
    spec.Check();
  } catch (const FileError&) {
    throw;
  } catch (const UserError& e) {
    throw FileError(path, e.what());
  }
  WSNERF_FILE_CHECK(fs::path(path).stem().string() == spec.name, path, "file name must be '",
                    spec.name, ".json' (its 'name')");
  return spec;
}

std::vector<std::string> ListAdapterSpecs(const std::string& dir_in) {
  const std::string dir = dir_in.empty() ? DefaultAdapterSpecDir() : dir_in;
  std::error_code ec;
  WSNERF_USER_CHECK(fs::is_directory(dir, ec), "adapter specs: folder ", dir,
                    " does not exist (set WSNERF_ADAPTERS or pass --specs)");
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().extension() == ".json")
      names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

AdapterSpec FindAdapterSpec(const std::string& name, const std::string& dir_in) {
  const std::string dir = dir_in.empty() ? DefaultAdapterSpecDir() : dir_in;
  const fs::path path = fs::path(dir) / (name + ".json");
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    std::string known;
    for (const std::string& n : ListAdapterSpecs(dir)) known += (known.empty() ? "" : ", ") + n;
    throw UserError("unknown external method '" + name + "': no " + path.string() +
                    " (known: " + known + ")");
  }
  return ReadAdapterSpec(path.string());
}

std::string QuoteShellWord(const std::string& s) {
  if (!s.empty() && s.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                                        "0123456789_-./=:,+@%") == std::string::npos)
    return s;
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string FillTemplate(const std::string& text, const std::map<std::string, std::string>& values,
                         bool shell_quote, const std::string& context) {
  std::string out;
  size_t i = 0;
  while (i < text.size()) {
    const char c = text[i];
    // A '{' that does not open a {word} or {word!raw} placeholder is literal (shell braces).
    if (c == '{') {
      size_t j = i + 1;
      while (j < text.size() && (std::isalnum(static_cast<unsigned char>(text[j])) || text[j] == '_')) ++j;
      bool raw = false;
      size_t end = j;
      if (text.compare(j, 4, "!raw") == 0) {
        raw = true;
        end = j + 4;
      }
      if (j > i + 1 && end < text.size() && text[end] == '}') {
        const std::string key = text.substr(i + 1, j - i - 1);
        auto it = values.find(key);
        WSNERF_USER_CHECK(it != values.end(), context, ": unknown placeholder {", key, "} in '",
                          text, "'");
        out += shell_quote && !raw ? QuoteShellWord(it->second) : it->second;
        i = end + 1;
        continue;
      }
    }
    out += c;
    ++i;
  }
  return out;
}

std::string FillRenderName(const std::string& pattern, int index, int test, const std::string& name,
                           const std::string& context) {
  std::string out;
  size_t i = 0;
  while (i < pattern.size()) {
    if (pattern[i] != '{') {
      out += pattern[i++];
      continue;
    }
    const size_t close = pattern.find('}', i);
    WSNERF_USER_CHECK(close != std::string::npos, context, ": unclosed '{' in '", pattern, "'");
    const std::string field = pattern.substr(i + 1, close - i - 1);
    const std::string key = field.substr(0, field.find(':'));
    const std::string format = field.find(':') == std::string::npos ? "" : field.substr(field.find(':') + 1);
    if (key == "name") {
      WSNERF_USER_CHECK(format.empty(), context, ": {name} takes no format in '", pattern, "'");
      out += name;
    } else if (key == "index" || key == "test") {
      int width = 0;
      if (!format.empty()) {
        WSNERF_USER_CHECK(format.size() >= 3 && format[0] == '0' && format.back() == 'd' &&
                              format.substr(1, format.size() - 2).find_first_not_of("0123456789") ==
                                  std::string::npos,
                          context, ": format '", format, "' in '", pattern, "' must be 0<N>d");
        width = std::stoi(format.substr(1, format.size() - 2));
      }
      std::string digits = std::to_string(key == "index" ? index : test);
      if (static_cast<int>(digits.size()) < width) digits.insert(0, width - digits.size(), '0');
      out += digits;
    } else {
      throw UserError(context + ": unknown field {" + field + "} in render file '" + pattern +
                      "' (index, test, name)");
    }
    i = close + 1;
  }
  return out;
}

}  // namespace wsnerf
