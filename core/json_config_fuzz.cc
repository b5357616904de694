// libFuzzer target: config JSON (ReadJsonFile, the strict JsonObjectReader of XxxOptions
// structs, and `--set a.b=value` overrides). Input: first line = an override, rest = the file.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/fuzz_input.h"
#include "core/json_config.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t newline = input.find('\n');
  const std::string assignment = newline == std::string::npos ? "" : input.substr(0, newline);
  const std::string body = newline == std::string::npos ? input : input.substr(newline + 1);
  const std::string path = wsnerf::fuzz::WriteScratch("config.json", body);
  try {
    wsnerf::Json json = wsnerf::ReadJsonFile(path);
    if (!assignment.empty()) {
      try {
        wsnerf::Json copy = json;
        wsnerf::ApplyOverride(&copy, assignment, assignment.size() % 2 == 0);
      } catch (const wsnerf::UserError&) {
      }
    }
    if (!json.is_object()) return 0;
    wsnerf::JsonObjectReader reader(json, path);
    bool b = false;
    int i = 0;
    int64_t l = 0;
    double d = 0;
    float f = 0;
    std::string s;
    std::vector<double> vd;
    std::vector<int> vi;
    std::vector<std::string> vs;
    reader.Read("bool", &b);
    reader.Read("int", &i);
    reader.Read("int64", &l);
    reader.Read("double", &d);
    reader.Read("float", &f);
    reader.Read("string", &s);
    reader.Read("doubles", &vd);
    reader.Read("ints", &vi);
    reader.Read("strings", &vs);
    wsnerf::JsonObjectReader child = reader.Child("trainer");
    child.Read("iterations", &i);
    child.Read("lr", &d);
    child.Require("name", &s);
    child.Finish();
    reader.Finish();
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
