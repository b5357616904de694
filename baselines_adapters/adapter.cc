#include "baselines_adapters/adapter.h"

#include <fnmatch.h>
#include <sys/resource.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>

#include "core/atomic_file.h"
#include "core/environment.h"
#include "core/error.h"
#include "core/image_io.h"
#include "core/natural_sort.h"
#include "core/process.h"
#include "core/run_folder.h"
#include "datasets/colmap_scene.h"
#include "datasets/scene_io.h"
#include "metrics/evaluate_renders.h"
#include "metrics/protocol.h"

namespace wsnerf {
namespace fs = std::filesystem;
namespace {

std::string ConfigPath(const std::string& dir) { return (fs::path(dir) / "config.json").string(); }
std::string ResultsPath(const std::string& dir) { return (fs::path(dir) / "results.json").string(); }
std::string ManifestPath(const std::string& dir) {
  return (fs::path(dir) / "export" / "manifest.json").string();
}
std::string DataDir(const std::string& dir) {
  return fs::absolute(fs::path(dir) / "export" / "data").lexically_normal().string();
}
std::string ExternalDir(const std::string& dir) {
  return fs::absolute(fs::path(dir) / "external").lexically_normal().string();
}
std::string RunJsonPath(const std::string& dir) { return (fs::path(ExternalDir(dir)) / "run.json").string(); }
std::string LogPath(const std::string& dir) { return (fs::path(ExternalDir(dir)) / "log.txt").string(); }

std::string EnvName(const std::string& adapter) {
  std::string s = adapter;
  for (char& c : s) c = c == '-' ? '_' : static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string GetEnv(const std::string& name) {
  const char* v = std::getenv(name.c_str());
  return v == nullptr ? "" : v;
}

// Output of a short command (git queries), trailing newline removed, "" on failure.
std::string CaptureCommand(const std::string& command, int* status) {
  ProcessResult r = RunCommandCapture(command, StderrTo::kDiscard);
  *status = r.exit_code;
  std::string& out = r.output;
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

Json GitRecord(const std::string& repo) {
  int status = 0;
  const std::string q = QuoteShellWord(repo);
  const std::string commit = CaptureCommand("git -C " + q + " rev-parse HEAD", &status);
  if (status != 0 || commit.empty()) return {{"commit", "unknown (not a git checkout)"}, {"dirty", nullptr}};
  const std::string changes =
      CaptureCommand("git -C " + q + " status --porcelain --untracked-files=no", &status);
  const std::string remote = CaptureCommand("git -C " + q + " config --get remote.origin.url", &status);
  Json j = {{"commit", commit}, {"dirty", !changes.empty()}};
  if (!remote.empty()) j["remote"] = remote;
  return j;
}

std::string TailOfFile(const std::string& path, size_t lines) {
  std::ifstream in(path);
  std::vector<std::string> all;
  std::string line;
  while (std::getline(in, line)) all.push_back(line);
  std::string out;
  for (size_t i = all.size() > lines ? all.size() - lines : 0; i < all.size(); ++i) out += "\n    " + all[i];
  return out;
}

void AppendToFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::app);
  out << text;
}

// Runs `command` with /bin/sh -c in `cwd`, stdin /dev/null, stdout and stderr appended to
// `log`; the exit status (128 + signal when killed, 126 when the log cannot be opened, 127 when
// the shell cannot start).
int RunShell(const std::string& command, const std::string& cwd, const std::string& log) {
  LaunchOptions options;
  options.argv = {"/bin/sh", "-c", command};
  options.cwd = cwd;
  options.stdin_from = StdinFrom::kNull;
  options.output_to = OutputTo::kAppendToLog;
  options.log_path = log;
  try {
    return RunProcess(options).exit_code;
  } catch (const LaunchError& e) {
    WSNERF_USER_CHECK(e.stage() != LaunchStage::kFork, "cannot fork to run: ", command);
    return e.stage() == LaunchStage::kOpenLog ? 126 : 127;
  }
}

// Folders matching an absolute pattern whose components may hold * ? [...] (fnmatch).
std::vector<std::string> GlobFolders(const std::string& pattern) {
  const fs::path p = fs::path(pattern).lexically_normal();
  std::vector<fs::path> current = {p.root_path()};
  for (const fs::path& part : p.relative_path()) {
    const std::string s = part.string();
    std::vector<fs::path> next;
    const bool wild = s.find_first_of("*?[") != std::string::npos;
    for (const fs::path& base : current) {
      std::error_code ec;
      if (!wild) {
        if (fs::is_directory(base / part, ec)) next.push_back(base / part);
        continue;
      }
      if (!fs::is_directory(base, ec)) continue;
      for (const auto& entry : fs::directory_iterator(base, ec)) {
        if (entry.is_directory(ec) && fnmatch(s.c_str(), entry.path().filename().c_str(), 0) == 0)
          next.push_back(entry.path());
      }
    }
    current = next;
    if (current.empty()) break;
  }
  std::vector<std::string> out;
  for (const fs::path& c : current) out.push_back(c.string());
  std::sort(out.begin(), out.end(), NaturalLess);
  return out;
}

struct Resolved {
  AdapterSpec spec;
  Json config;
  std::string hash;
  std::map<std::string, std::string> variables;  // spec defaults + --set
};

Resolved Resolve(const AdapterJob& job) {
  job.Check();
  Resolved r;
  const std::string name = IsExternalMethod(job.method) ? ExternalAdapterName(job.method) : job.method;
  r.spec = FindAdapterSpec(name, job.specs_dir);
  r.variables = r.spec.variables;
  for (const std::string& set : job.sets) {
    const size_t eq = set.find('=');
    WSNERF_USER_CHECK(eq != std::string::npos && eq > 0, "adapter '", name, "': --set '", set,
                      "': expected variable=value");
    const std::string key = set.substr(0, eq);
    if (r.variables.count(key) == 0) {
      std::string known;
      for (const auto& [k, v] : r.spec.variables) known += (known.empty() ? "" : ", ") + k;
      throw UserError("adapter '" + name + "': --set '" + set + "': unknown variable '" + key +
                      "' (" + r.spec.path + " has: " + (known.empty() ? "none" : known) + ")");
    }
    r.variables[key] = set.substr(eq + 1);
  }
  const fs::path scene_path = fs::absolute(job.scene_dir).lexically_normal();
  std::string scene_name = scene_path.filename().string();
  if (scene_name.empty()) scene_name = scene_path.parent_path().filename().string();
  std::string dataset = job.dataset;
  if (dataset.empty()) dataset = scene_path.parent_path().filename().string();
  Json vars = Json::object();
  for (const auto& [k, v] : r.variables) vars[k] = v;
  r.config = {{"method", std::string(kExternalPrefix) + name},
              {"adapter", name},
              {"scene_dir", scene_path.string()},
              {"scene", scene_name},
              {"dataset", dataset},
              {"seed", job.seed},
              {"preset", "external"},
              {"protocol", job.protocol},
              {"spec", {{"file", r.spec.path}, {"sha256", r.spec.sha256}}},
              {"layout", AdapterLayoutName(r.spec.layout)},
              {"variables", vars}};
  if (r.spec.layout == AdapterLayout::kColmap) r.config["frustum_points"] = job.frustum_points;
  r.hash = AdapterConfigHash(r.config);
  return r;
}

// Makes the run directory hold this config: a run of another config is moved into
// superseded/<hash>/ (--supersede, the adapters' only way out; no log line) or refused. A
// config.json that already holds this config is left as it is (its export may be in use).
void ClaimRunDir(const AdapterJob& job, const Resolved& r) {
  RunFolderOptions o;
  o.entries = {"config.json", "export", "external", "renders", "results.json"};
  o.offers_supersede = true;
  o.supersede = job.supersede;
  o.rewrite_same_config = false;
  Json config = r.config;
  config["config_hash"] = r.hash;
  ClaimRunFolder(job.out_dir, config, o);
}

std::string ResolveRepo(const AdapterJob& job, const AdapterSpec& spec) {
  if (!job.repo.empty()) return fs::absolute(job.repo).lexically_normal().string();
  const std::string env = GetEnv(AdapterRepoEnvVar(spec.name));
  if (!env.empty()) return fs::absolute(env).lexically_normal().string();
  if (!spec.default_repo.empty()) {
    const std::string adapters = fs::path(spec.path).parent_path().string();
    return fs::absolute(FillTemplate(spec.default_repo, {{"adapters", adapters}}, false, spec.path))
        .lexically_normal()
        .string();
  }
  return "";
}

std::string ResolvePython(const AdapterJob& job, const AdapterSpec& spec) {
  if (!job.python.empty()) return job.python;
  for (const std::string& var : {AdapterPythonEnvVar(spec.name), std::string("WSNERF_PYTHON")}) {
    const std::string v = GetEnv(var);
    if (!v.empty()) return v;
  }
  // Debian's interpreter sees Debian's python3-* packages; a python3 earlier on PATH (pyenv, a
  // virtual environment) may not.
  std::error_code ec;
  if (fs::exists("/usr/bin/python3", ec)) return "/usr/bin/python3";
  return "python3";
}

// Built-in placeholders plus the variables (whose values may use the built-ins and each other).
std::map<std::string, std::string> TemplateValues(const AdapterJob& job, const Resolved& r,
                                                  const std::string& repo, const std::string& python,
                                                  const std::string& out_folder, int hold) {
  std::map<std::string, std::string> values = {
      {"repo", repo},
      {"python", python},
      {"data", DataDir(job.out_dir)},
      {"out", out_folder},
      {"config", r.spec.config_file.empty() ? ""
                                            : (fs::path(ExternalDir(job.out_dir)) / r.spec.config_file).string()},
      {"adapters", fs::path(r.spec.path).parent_path().string()},
      {"scene", r.config["scene"].get<std::string>()},
      {"dataset", r.config["dataset"].get<std::string>()},
      {"seed", std::to_string(job.seed)},
      {"hold", std::to_string(hold)}};
  // Two passes: a variable may name another variable ("testset_every": "{iterations}"), whose
  // value may in turn use the built-ins.
  std::map<std::string, std::string> first = values;
  for (const auto& [k, v] : r.variables) first.emplace(k, v);
  std::map<std::string, std::string> once = values;
  for (const auto& [k, v] : r.variables)
    once[k] = FillTemplate(v, first, false, r.spec.path + ": variables." + k);
  for (const auto& [k, v] : r.variables)
    values[k] = FillTemplate(once[k], once, false, r.spec.path + ": variables." + k);
  return values;
}

ExportManifest ReadManifest(const AdapterJob& job, const Resolved& r) {
  const std::string path = ManifestPath(job.out_dir);
  WSNERF_USER_CHECK(fs::exists(path), "adapter '", r.spec.name, "': ", job.out_dir,
                    " has no export (run `wsnerf adapter export` first): ", path, " missing");
  const Json j = ReadJsonFile(path);
  WSNERF_FILE_CHECK(j.value("config_hash", std::string()) == r.hash, path,
                    "was exported for another config; export again");
  return ExportManifest::FromJson(j, path);
}

std::string CommandList(const std::vector<std::string>& commands) {
  std::string s;
  for (const std::string& c : commands) s += (s.empty() ? "" : " && ") + c;
  return s;
}

bool AllTestViewsHaveGt(const Scene& scene, const ExportManifest& manifest) {
  for (const ExportedView& e : manifest.views)
    if (e.placeholder) return false;
  for (int v : scene.TestIndices())
    if (scene.views[v].image_path.empty() || !fs::exists(scene.ResolvePath(scene.views[v].image_path)))
      return false;
  return !scene.TestIndices().empty();
}

// What an import's messages name: whose step, its log, the commands that ran.
struct ImportContext {
  std::string who;
  std::string log;
  std::string commands;
  std::string Where() const { return " (command: " + commands + "; log: " + log + ")"; }
};

// run.json of a finished run of this config.
Json ReadFinishedRun(const AdapterJob& job, const Resolved& r) {
  const std::string who = "adapter '" + r.spec.name + "'";
  const std::string log = LogPath(job.out_dir);
  const std::string run_path = RunJsonPath(job.out_dir);
  WSNERF_USER_CHECK(fs::exists(run_path), who, ": no finished run in ", job.out_dir, " (", run_path,
                    " missing: run `wsnerf adapter run` first; log: ", log, ")");
  Json run = ReadJsonFile(run_path);
  WSNERF_FILE_CHECK(
      run.value("config_hash", std::string()) == r.hash && run.value("status", "") == "ok",
      run_path, "belongs to another config or did not finish; run again");
  return run;
}

// The render folder: the first pattern with a match, its naturally last match (latest iteration).
std::string FindRenderDir(const Resolved& r, const std::map<std::string, std::string>& values,
                          const ImportContext& context) {
  std::string render_dir;
  std::string tried;
  for (size_t i = 0; i < r.spec.render_dirs.size() && render_dir.empty(); ++i) {
    const std::string pattern =
        FillTemplate(r.spec.render_dirs[i], values, false,
                     r.spec.path + ": renders.dirs[" + std::to_string(i) + "]");
    tried += (tried.empty() ? "" : ", ") + pattern;
    const std::vector<std::string> found = GlobFolders(pattern);
    if (!found.empty()) render_dir = found.back();
  }
  WSNERF_USER_CHECK(!render_dir.empty(), context.who, ": no test renders: no folder matches ",
                    tried, context.Where());
  return render_dir;
}

struct ImportedRenders {
  Json mapping = Json::object();  // test view name -> the official render, relative to out_dir
  std::vector<RenderedView> views;
};

// The official renders are copied as 8-bit PNGs (as native runs save theirs) and evaluated
// from those files, like a native run's.
ImportedRenders CopyRenders(const AdapterJob& job, const Resolved& r, const Scene& scene,
                            const ExportManifest& manifest, const std::string& render_dir,
                            const ImportContext& context) {
  const fs::path out_renders = fs::path(job.out_dir) / "renders" / "test";
  fs::remove_all(out_renders);
  CreateDirectories(out_renders.string());
  ImportedRenders out;
  for (const ExportedView& e : manifest.views) {
    if (e.test < 0) continue;
    const View& view = scene.views[e.index];
    WSNERF_USER_CHECK(view.name == e.name, context.who, ": view ", e.index, " is '", view.name,
                      "' in the scene but '", e.name, "' in the export; export again");
    const std::string file =
        FillRenderName(r.spec.render_file, e.index, e.test, e.name, r.spec.path + ": renders.file");
    const fs::path src = fs::path(render_dir) / file;
    WSNERF_USER_CHECK(fs::exists(src), context.who, ": render of test view '", e.name,
                      "' missing: expected ", src.string(), context.Where());
    const std::string dst = (out_renders / (e.name + ".png")).string();
    WriteImage(dst, ToSrgb(ReadImage(src.string())));
    out.mapping[e.name] = fs::path(src).lexically_relative(fs::path(job.out_dir)).string();
    out.views.push_back({e.name, dst, scene.ResolvePath(view.image_path)});
  }
  return out;
}

// results.json's "external" record: which official code made the renders, and how.
Json ExternalRecord(const Resolved& r, const Json& run, const ExportManifest& manifest,
                    const ImportedRenders& renders, const std::string& render_dir,
                    const std::string& log, const std::string& shim_record) {
  Json placeholders = Json::array();
  for (const ExportedView& e : manifest.views)
    if (e.placeholder) placeholders.push_back(e.name);
  // cpu_shim.py's record (what it patched, versions, exit status) when the command used it.
  Json shim = nullptr;
  std::error_code ec;
  if (fs::is_regular_file(shim_record, ec)) shim = ReadJsonFile(shim_record);
  return {{"adapter", r.spec.name},
          {"title", r.spec.title},
          {"paper", r.spec.paper},
          {"paper_row", r.spec.paper_row},
          {"layout", AdapterLayoutName(r.spec.layout)},
          {"repository", run["repository"]},
          {"python", run["python"]},
          {"commands", run["commands"]},
          {"exit_codes", run["exit_codes"]},
          {"seconds", run.value("seconds", 0.0)},
          {"variables", r.config["variables"]},
          {"shim", shim},
          {"log", log},
          {"spec", {{"file", r.spec.path}, {"sha256", r.spec.sha256}}},
          {"render_dir", render_dir},
          {"render_files", renders.mapping},
          {"placeholders", placeholders}};
}

// The same results.json as a native run's, plus the "external" record.
Json ResultsJson(const AdapterJob& job, const Resolved& r, const Json& run,
                 const ExportManifest& manifest, const std::string& protocol,
                 const RenderEvaluation& evaluation, const ImportedRenders& renders,
                 const std::string& render_dir, const std::string& log) {
  const Json& metrics = evaluation.summary;
  Json weights = metrics.value("weights", Json::object());
  weights["controller"] = "none";
  return {
      {"method", r.config["method"]},
      {"dataset", r.config["dataset"]},
      {"scene", r.config["scene"]},
      {"scene_dir", r.config["scene_dir"]},
      {"seed", job.seed},
      {"preset", "external"},
      {"config_hash", r.hash},
      {"protocol", protocol},
      {"metrics", metrics.value("metrics", Json::array())},
      {"mean", metrics.value("mean", Json::object())},
      {"per_image", metrics.value("per_image", Json::object())},
      {"count", static_cast<int>(renders.views.size())},
      {"weights", weights},
      {"timings",
       {{"train_seconds", run.value("seconds", 0.0)},
        {"eval_seconds", evaluation.seconds},
        {"peak_memory_bytes", run.value("peak_child_memory_bytes", int64_t{0})}}},
      {"environment", EnvironmentJson("external")},
      {"poses", ReadPosesRecord(r.config["scene_dir"].get<std::string>())},  // as `wsnerf train`
      {"sha256", {{"renders", evaluation.render_sha256}, {"gt", evaluation.gt_sha256}}},
      {"renders_dir", "renders/test"},
      {"external", ExternalRecord(r, run, manifest, renders, render_dir, log,
                                  (fs::path(ExternalDir(job.out_dir)) / "output" / "cpu_shim.json").string())}};
}

}  // namespace

void AdapterJob::Check() const {
  WSNERF_USER_CHECK(!method.empty(), "adapter: --method is required");
  WSNERF_USER_CHECK(!scene_dir.empty(), "adapter: --scene is required");
  WSNERF_USER_CHECK(!out_dir.empty(), "adapter: --out is required");
  std::error_code ec;
  WSNERF_USER_CHECK(fs::is_directory(scene_dir, ec), scene_dir, ": scene folder not found");
  WSNERF_USER_CHECK(protocol == "auto" || protocol == "blurrf" || protocol == "nerfbaselines" ||
                        protocol == "real",
                    "adapter: --protocol must be auto, blurrf, nerfbaselines or real");
  WSNERF_USER_CHECK(frustum_points >= 1, "adapter: --frustum-points must be >= 1");
}

std::string AdapterRepoEnvVar(const std::string& adapter) { return "WSNERF_REPO_" + EnvName(adapter); }
std::string AdapterPythonEnvVar(const std::string& adapter) {
  return "WSNERF_PYTHON_" + EnvName(adapter);
}

Json ResolveAdapterConfig(const AdapterJob& job) { return Resolve(job).config; }

std::string AdapterConfigHash(const Json& config) { return ConfigHash(config); }

bool AdapterJobDone(const std::string& out_dir, const std::string& hash) {
  return RunIsDone(out_dir, hash);
}

ExportManifest AdapterExport(const AdapterJob& job) {
  const Resolved r = Resolve(job);
  ClaimRunDir(job, r);
  const Scene scene = ReadScene(job.scene_dir);
  const std::string data = DataDir(job.out_dir);
  // A half-written export (killed) is redone from scratch; the manifest is written last.
  fs::remove(ManifestPath(job.out_dir));
  fs::remove_all(data);
  ExportOptions options;
  options.layout = r.spec.layout;
  options.frustum_points = job.frustum_points;
  options.seed = job.seed;
  ExportManifest manifest = ExportSceneLayout(scene, data, options);
  Json j = manifest.ToJson();
  j["config_hash"] = r.hash;
  j["method"] = r.config["method"];
  j["scene_dir"] = r.config["scene_dir"];
  WriteJsonFile(ManifestPath(job.out_dir), j);
  return manifest;
}

Json AdapterRun(const AdapterJob& job) {
  const Resolved r = Resolve(job);
  const ExportManifest manifest = ReadManifest(job, r);
  const std::string ext = ExternalDir(job.out_dir);
  CreateDirectories(ext);
  const std::string log = LogPath(job.out_dir);
  const std::string partial = (fs::path(ext) / "output.partial").string();
  const std::string output = (fs::path(ext) / "output").string();
  const std::string repo = ResolveRepo(job, r.spec);
  const std::string python = ResolvePython(job, r.spec);
  const auto values = TemplateValues(job, r, repo.empty() ? "<no repository>" : repo, python,
                                     partial, manifest.hold);
  std::vector<std::string> commands;
  for (size_t i = 0; i < r.spec.command.size(); ++i)
    commands.push_back(FillTemplate(r.spec.command[i], values, true,
                                    r.spec.path + ": command[" + std::to_string(i) + "]"));
  const std::string who = "adapter '" + r.spec.name + "'";
  // A new attempt starts from a clean slate: no run.json, no partial output, a fresh log.
  fs::remove(RunJsonPath(job.out_dir));
  fs::remove_all(partial);
  fs::remove_all(output);
  WriteFileAtomic(log, "# " + who + " on " + r.config["scene_dir"].get<std::string>() + "\n");
  std::error_code ec;
  if (repo.empty() || !fs::is_directory(repo, ec)) {
    const std::string msg =
        who + ": repository " + (repo.empty() ? std::string("not given") : "folder " + repo + " does not exist") +
        " (clone " + r.spec.repository + " and pass --repo DIR or set " +
        AdapterRepoEnvVar(r.spec.name) + "); command: " + CommandList(commands) + "; log: " + log;
    AppendToFile(log, msg + "\n");
    throw UserError(msg);
  }
  if (!r.spec.config_file.empty()) {
    std::string text;
    for (size_t i = 0; i < r.spec.config.size(); ++i)
      text += FillTemplate(r.spec.config[i], values, false,
                           r.spec.path + ": config[" + std::to_string(i) + "]") + "\n";
    WriteFileAtomic(values.at("config"), text);
  }
  CreateDirectories(partial);
  const Json git = GitRecord(repo);
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  Json exit_codes = Json::array();
  for (size_t i = 0; i < commands.size(); ++i) {
    AppendToFile(log, "\n$ cd " + QuoteShellWord(repo) + " && " + commands[i] + "\n");
    const int rc = RunShell(commands[i], repo, log);
    exit_codes.push_back(rc);
    if (rc != 0) {
      AppendToFile(log, "# step " + std::to_string(i + 1) + " exited with status " + std::to_string(rc) + "\n");
      throw UserError(who + ": step " + std::to_string(i + 1) + "/" + std::to_string(commands.size()) +
                      " exited with status " + std::to_string(rc) + "; command: " + commands[i] +
                      "; log: " + log + "; its last lines:" + TailOfFile(log, 6));
    }
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
  fs::rename(partial, output);
  struct rusage usage {};
  getrusage(RUSAGE_CHILDREN, &usage);
  Json run = {{"status", "ok"},
              {"config_hash", r.hash},
              {"method", r.config["method"]},
              {"adapter", r.spec.name},
              {"repository", {{"url", r.spec.repository},
                              {"path", repo},
                              {"commit", git["commit"]},
                              {"dirty", git["dirty"]},
                              {"checked_commit", r.spec.checked_commit}}},
              {"python", python},
              {"commands", commands},
              {"command_templates", r.spec.command},
              {"cwd", repo},
              {"exit_codes", exit_codes},
              {"seconds", seconds},
              {"peak_child_memory_bytes", static_cast<int64_t>(usage.ru_maxrss) * 1024},
              {"log", log},
              {"output", output},
              {"output_while_running", partial}};
  if (git.contains("remote")) run["repository"]["remote"] = git["remote"];
  WriteJsonFile(RunJsonPath(job.out_dir), run);  // last, atomically
  return run;
}

Json AdapterImport(const AdapterJob& job) {
  const Resolved r = Resolve(job);
  const ExportManifest manifest = ReadManifest(job, r);
  const Json run = ReadFinishedRun(job, r);
  const ImportContext context{"adapter '" + r.spec.name + "'", LogPath(job.out_dir),
                              CommandList(run.at("commands").get<std::vector<std::string>>())};
  // The output as it lies now in this run directory (run.json's path is where it was made: a
  // run directory may have moved since).
  const std::string output = (fs::path(ExternalDir(job.out_dir)) / "output").string();
  const auto values = TemplateValues(job, r, run["repository"]["path"].get<std::string>(),
                                     run["python"].get<std::string>(), output, manifest.hold);
  const std::string render_dir = FindRenderDir(r, values, context);
  const Scene scene = ReadScene(r.config["scene_dir"].get<std::string>());
  WSNERF_USER_CHECK(scene.views.size() == manifest.views.size(), context.who,
                    ": the scene changed since the export (", scene.views.size(),
                    " views, export has ", manifest.views.size(), "); export again");
  std::string protocol = r.config["protocol"].get<std::string>();
  if (protocol == "auto") protocol = AllTestViewsHaveGt(scene, manifest) ? "blurrf" : "real";
  const ImportedRenders renders = CopyRenders(job, r, scene, manifest, render_dir, context);
  MetricResources resources;
  resources.models_dir = job.models_dir;
  const MetricEvaluator evaluator(protocol, resources);
  RenderEvaluation evaluation;
  try {
    evaluation = EvaluateRenders(evaluator, renders.views);
  } catch (const UserError& e) {  // e.g. the official code rendered another size: say whose
    throw UserError(context.who + ": " + e.what() + context.Where());
  }
  const Json results =
      ResultsJson(job, r, run, manifest, protocol, evaluation, renders, render_dir, context.log);
  WriteJsonFile(ResultsPath(job.out_dir), results);  // last, atomically
  return results;
}

AdapterOutcome AdapterAll(const AdapterJob& job) {
  const Resolved r = Resolve(job);
  AdapterOutcome outcome;
  outcome.results_path = ResultsPath(job.out_dir);
  if (std::optional<Json> done = ReadDoneResults(job.out_dir, r.hash)) {
    outcome.skipped = true;
    outcome.results = std::move(*done);
    return outcome;
  }
  bool exported = false;
  try {
    ReadManifest(job, r);
    exported = fs::exists(ConfigPath(job.out_dir)) &&
               ReadJsonFile(ConfigPath(job.out_dir)).value("config_hash", std::string()) == r.hash;
  } catch (const UserError&) {
  }
  if (!exported) AdapterExport(job);
  bool ran = false;
  if (fs::exists(RunJsonPath(job.out_dir))) {
    try {
      const Json run = ReadJsonFile(RunJsonPath(job.out_dir));
      ran = run.value("status", "") == "ok" && run.value("config_hash", "") == r.hash &&
            fs::is_directory(run.value("output", ""));
    } catch (const std::exception&) {
    }
  }
  if (!ran) AdapterRun(job);
  outcome.results = AdapterImport(job);
  return outcome;
}

}  // namespace wsnerf
