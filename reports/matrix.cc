#include "reports/matrix.h"

#include <algorithm>
#include <filesystem>

#include "core/external_method.h"
#include "engine/trainer/train_presets.h"
#include "methods/method_registry.h"
#ifdef WSNERF_HAVE_ADAPTERS
#include "baselines_adapters/adapter_spec.h"
#endif

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

// A native method of the registry, or external:<name> with a spec in baselines_adapters/.
void CheckMethodName(const std::string& method) {
  if (!IsExternalMethod(method)) {
    FindMethod(method);
    return;
  }
#ifdef WSNERF_HAVE_ADAPTERS
  FindAdapterSpec(ExternalAdapterName(method));
#else
  throw UserError("method '" + method + "': this build has no baselines_adapters library");
#endif
}

}  // namespace

const std::vector<uint64_t>& MatrixSpec::SeedsOf(const std::string& method) const {
  auto it = method_seeds.find(method);
  return it == method_seeds.end() ? seeds : it->second;
}

PosesSource ParsePosesSource(const std::string& name, const std::string& context) {
  return ParseEnum<PosesSource>(name, context);
}

const char* PosesSourceName(PosesSource source) {
  return EnumName(source);
}

void MatrixSpec::Check() const {
  WSNERF_USER_CHECK(!name.empty() && name.find('/') == std::string::npos,
                    "matrix: name must be a non-empty folder name");
  WSNERF_USER_CHECK(!datasets.empty(), "matrix '", name, "': no datasets");
  WSNERF_USER_CHECK(!methods.empty(), "matrix '", name, "': no methods");
  WSNERF_USER_CHECK(!seeds.empty(), "matrix '", name, "': no seeds");
  WSNERF_USER_CHECK(test_scenes >= 0, "matrix '", name, "': test_scenes must be >= 0 (got ",
                    test_scenes, ")");
  TrainPreset(preset);  // throws for an unknown preset
  for (const std::string& method : methods) CheckMethodName(method);
  for (const auto& [method, list] : method_overrides) {
    (void)list;
    WSNERF_USER_CHECK(std::find(methods.begin(), methods.end(), method) != methods.end(),
                      "matrix '", name, "': method_overrides names '", method,
                      "', which is not in methods");
  }
  for (const auto& [method, list] : method_seeds) {
    WSNERF_USER_CHECK(std::find(methods.begin(), methods.end(), method) != methods.end(),
                      "matrix '", name, "': method_seeds names '", method, "', which is not in methods");
    WSNERF_USER_CHECK(!list.empty(), "matrix '", name, "': method_seeds of '", method, "' is empty");
  }
  for (const auto& [method, options] : external) {
    (void)options;
    WSNERF_USER_CHECK(IsExternalMethod(method), "matrix '", name, "': external names '", method,
                      "', which is not an external:<name> method");
    bool used = std::find(methods.begin(), methods.end(), method) != methods.end();
    for (const MatrixDataset& d : datasets)
      used |= std::find(d.methods.begin(), d.methods.end(), method) != d.methods.end();
    WSNERF_USER_CHECK(used, "matrix '", name, "': external names '", method,
                      "', which no dataset runs");
  }
}

MatrixSpec ParseMatrix(const Json& json, const std::string& source, const std::string& base_dir) {
  MatrixSpec spec;
  JsonObjectReader reader(json, source);
  reader.Read("name", &spec.name);
  reader.Read("preset", &spec.preset);
  reader.Read("methods", &spec.methods);
  reader.Read("overrides", &spec.overrides);
  reader.Read("protocol", &spec.protocol);
  reader.Read("test_scenes", &spec.test_scenes);
  const auto read_seeds = [&](JsonObjectReader& from, const std::string& key, const std::string& where) {
    std::vector<int> seeds;
    from.Read(key, &seeds);
    std::vector<uint64_t> out;
    for (int s : seeds) {
      WSNERF_USER_CHECK(s >= 0, where, ": seeds must be >= 0");
      out.push_back(static_cast<uint64_t>(s));
    }
    return out;
  };
  if (reader.Has("seeds")) spec.seeds = read_seeds(reader, "seeds", source + ".seeds");
  if (json.contains("method_seeds")) {
    reader.Skip("method_seeds");
    JsonObjectReader m(json["method_seeds"], source + ".method_seeds");
    for (auto it = json["method_seeds"].begin(); it != json["method_seeds"].end(); ++it)
      spec.method_seeds[it.key()] = read_seeds(m, it.key(), source + ".method_seeds." + it.key());
  }
  WSNERF_USER_CHECK(json.contains("datasets") && json["datasets"].is_array(), source,
                    ".datasets: expected an array of {name, root, scenes}");
  reader.Skip("datasets");
  for (size_t i = 0; i < json["datasets"].size(); ++i) {
    JsonObjectReader d(json["datasets"][i], source + ".datasets[" + std::to_string(i) + "]");
    MatrixDataset dataset;
    d.Require("name", &dataset.name);
    d.Require("root", &dataset.root);
    d.Read("scenes", &dataset.scenes);
    d.Read("methods", &dataset.methods);
    std::string poses = PosesSourceName(dataset.poses);
    d.Read("poses", &poses);
    d.Read("set", &dataset.overrides);
    d.Finish();
    dataset.poses = ParsePosesSource(poses, source + ".datasets[" + std::to_string(i) + "].poses");
    for (const std::string& method : dataset.methods) CheckMethodName(method);
    if (!fs::path(dataset.root).is_absolute() && !base_dir.empty())
      dataset.root = (fs::path(base_dir) / dataset.root).lexically_normal().string();
    spec.datasets.push_back(dataset);
  }
  if (json.contains("method_overrides")) {
    reader.Skip("method_overrides");
    JsonObjectReader m(json["method_overrides"], source + ".method_overrides");
    for (auto it = json["method_overrides"].begin(); it != json["method_overrides"].end(); ++it) {
      std::vector<std::string> list;
      m.Read(it.key(), &list);
      spec.method_overrides[it.key()] = list;
    }
  }
  if (json.contains("external")) {
    reader.Skip("external");
    WSNERF_USER_CHECK(json["external"].is_object(), source,
                      ".external: expected {\"external:<name>\": {\"repo\", \"python\", \"set\"}}");
    for (auto it = json["external"].begin(); it != json["external"].end(); ++it) {
      const std::string method = IsExternalMethod(it.key()) ? it.key() : kExternalPrefix + it.key();
      JsonObjectReader e(it.value(), source + ".external." + it.key());
      ExternalMethodOptions options;
      e.Read("repo", &options.repo);
      e.Read("python", &options.python);
      e.Read("set", &options.sets);
      e.Finish();
      if (!options.repo.empty() && !fs::path(options.repo).is_absolute() && !base_dir.empty())
        options.repo = (fs::path(base_dir) / options.repo).lexically_normal().string();
      WSNERF_USER_CHECK(spec.external.count(method) == 0, source, ".external: '", method,
                        "' is given twice");
      spec.external[method] = options;
    }
  }
  reader.Finish();
  try {
    spec.Check();
  } catch (const UserError& e) {  // the file's path first, like every other reader error
    throw UserError(source + ": " + e.what());
  }
  return spec;
}

MatrixSpec ReadMatrixFile(const std::string& path, const std::string& data_root) {
  return ParseMatrix(ReadJsonFile(path), path,
                     data_root.empty() ? fs::path(path).parent_path().string() : data_root);
}

Json MatrixToJson(const MatrixSpec& spec) {
  Json j = {{"name", spec.name},       {"preset", spec.preset},       {"methods", spec.methods},
            {"seeds", spec.seeds},     {"overrides", spec.overrides}, {"protocol", spec.protocol},
            {"datasets", Json::array()}};
  if (spec.test_scenes > 0) j["test_scenes"] = spec.test_scenes;
  for (const MatrixDataset& d : spec.datasets) {
    Json dataset = {{"name", d.name}, {"root", d.root}};
    if (!d.scenes.empty()) dataset["scenes"] = d.scenes;
    if (!d.methods.empty()) dataset["methods"] = d.methods;
    if (d.poses != PosesSource::kGiven) dataset["poses"] = PosesSourceName(d.poses);
    if (!d.overrides.empty()) dataset["set"] = d.overrides;
    j["datasets"].push_back(dataset);
  }
  if (!spec.method_overrides.empty()) {
    j["method_overrides"] = Json::object();
    for (const auto& [method, list] : spec.method_overrides) j["method_overrides"][method] = list;
  }
  if (!spec.method_seeds.empty()) {
    j["method_seeds"] = Json::object();
    for (const auto& [method, list] : spec.method_seeds) j["method_seeds"][method] = list;
  }
  if (!spec.external.empty()) {
    j["external"] = Json::object();
    for (const auto& [method, o] : spec.external) {
      Json e = Json::object();
      if (!o.repo.empty()) e["repo"] = o.repo;
      if (!o.python.empty()) e["python"] = o.python;
      if (!o.sets.empty()) e["set"] = o.sets;
      j["external"][method] = e;
    }
  }
  return j;
}

std::vector<Job> ResolveJobs(const MatrixSpec& spec, const std::string& runs_root) {
  spec.Check();
  std::vector<Job> jobs;
  for (const MatrixDataset& dataset : spec.datasets) {
    std::error_code ec;
    WSNERF_FILE_CHECK(fs::is_directory(dataset.root, ec), dataset.root,
                      "dataset '", dataset.name, "': folder does not exist");
    std::vector<std::string> scenes = dataset.scenes;
    if (scenes.empty()) {
      for (const auto& entry : fs::directory_iterator(dataset.root))
        if (entry.is_directory()) scenes.push_back(entry.path().filename().string());
      std::sort(scenes.begin(), scenes.end());
    }
    WSNERF_FILE_CHECK(!scenes.empty(), dataset.root, "dataset '", dataset.name, "' has no scenes");
    for (const std::string& scene : scenes) {
      const fs::path scene_dir = fs::path(dataset.root) / scene;
      WSNERF_FILE_CHECK(fs::is_directory(scene_dir, ec), scene_dir.string(),
                        "scene folder does not exist");
      for (const std::string& method : dataset.methods.empty() ? spec.methods : dataset.methods) {
        for (uint64_t seed : spec.SeedsOf(method)) {
          Job job;
          job.dataset = dataset.name;
          job.scene = scene;
          job.method = method;
          job.seed = seed;
          job.scene_dir = scene_dir.string();
          job.poses = dataset.poses;
          // Method names may contain '/' (ablations such as ws-nerf/no-mamba): keep one level.
          std::string method_dir = method;
          std::replace(method_dir.begin(), method_dir.end(), '/', '+');
          std::replace(method_dir.begin(), method_dir.end(), ':', '+');  // external:<name>
          job.run_dir = (fs::path(runs_root) / spec.name / dataset.name / scene / method_dir /
                         ("seed" + std::to_string(seed)))
                            .string();
          job.overrides = spec.overrides;
          job.overrides.insert(job.overrides.end(), dataset.overrides.begin(),
                               dataset.overrides.end());
          auto it = spec.method_overrides.find(method);
          if (it != spec.method_overrides.end())
            job.overrides.insert(job.overrides.end(), it->second.begin(), it->second.end());
          jobs.push_back(job);
        }
      }
    }
  }
  return jobs;
}

MatrixSpec FreezeMatrix(const MatrixSpec& spec) {
  MatrixSpec frozen = spec;
  for (MatrixDataset& dataset : frozen.datasets) {
    std::vector<std::string> scenes;
    MatrixSpec one = spec;
    one.datasets = {dataset};
    for (const Job& job : ResolveJobs(one, "runs"))
      if (std::find(scenes.begin(), scenes.end(), job.scene) == scenes.end())
        scenes.push_back(job.scene);
    dataset.scenes = scenes;
    dataset.root = fs::absolute(dataset.root).lexically_normal().string();
  }
  return frozen;
}

}  // namespace wsnerf
