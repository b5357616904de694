#pragma once
// Specs of external methods (baselines_adapters/<method>.json): where the official code lives,
// which data layout its loader reads, the command lines that train and render it, where its test
// renders land and how their names map to our test views, its paper and the numbers Table I of
// the WS-NeRF paper prints for it.
//
// Command, config and render templates use {placeholders}:
//   built in  {repo} {python} {data} {out} {config} {adapters} {scene} {dataset} {seed} {hold}
//   variables the spec's "variables" (defaults) and --set key=value (a variable's value may use
//             the built-in placeholders and the other variables, e.g. "ddrf_scene": "wsnerf_{scene}",
//             "testset_every": "{iterations}")
// In a command each value is substituted shell-quoted; {name!raw} substitutes it verbatim (for a
// variable holding several arguments). In config lines and render patterns values are verbatim.
// Render file names use {index:0Nd} (the view's index in the scene's sorted order: the LLFF and
// BlurRF index that hold counts), {test:0Nd} (the k-th test view) or {name} (our view name).

#include <map>
#include <string>
#include <vector>

#include "core/enum_names.h"
#include "core/external_method.h"
#include "core/json_config.h"

namespace wsnerf {

// Data layouts the exporters write (baselines_adapters/layouts.h).
enum class AdapterLayout {
  kLlff,         // Deblur-NeRF, DP-NeRF, PDRF, ExBluRF
  kLlffBadNerf,  // BAD-NeRF: images/ (blurry), images_1/ (+ sharp novel views), images_test/
  kColmap,       // Deblurring-3DGS, BAGS: images/, sparse/0, hold=<k>
  kBlurRf,       // DeepDeblurRF (and the stand-in): blur/, nv/, hold=<k>
};
WSNERF_ENUM_NAMES(AdapterLayout, {
    {AdapterLayout::kLlff, "llff"}, {AdapterLayout::kLlffBadNerf, "llff_badnerf"},
    {AdapterLayout::kColmap, "colmap"}, {AdapterLayout::kBlurRf, "blurrf"}})
std::string AdapterLayoutName(AdapterLayout layout);  // "llff" | "llff_badnerf" | "colmap" | "blurrf"
AdapterLayout ParseAdapterLayout(const std::string& name);

struct AdapterSpec {
  std::string name;               // "deblur-nerf"; the matrix entry is "external:<name>"
  std::string title;              // display name ("Deblur-NeRF")
  Json paper = Json::object();    // {"title", "venue", "url"}
  std::string repository;         // official repository URL
  std::string checked_commit;     // commit whose loader this spec was checked against ("" = none)
  std::string default_repo;       // default --repo (a template; "" = must be given)
  std::string environment;        // how to make the Python environment (text)
  // Whether the official program runs on a machine without CUDA ("cpu": {"runs", "how"|"why"}):
  // how (baselines_adapters/cpu_shim.py and what it measured) or why not (file:line).
  enum class Cpu { kUnknown, kRuns, kNeedsCuda } cpu = Cpu::kUnknown;
  std::string cpu_note;
  AdapterLayout layout = AdapterLayout::kLlff;
  std::vector<std::string> loader;  // facts about the official loader the layout follows
  std::map<std::string, std::string> variables;  // defaults of the template variables
  std::string config_file;        // written into the job's external/ folder ("" = none)
  std::vector<std::string> config;   // its lines (templates)
  std::vector<std::string> command;  // steps, each run by /bin/sh -c in {repo}
  std::vector<std::string> render_dirs;  // candidate folders (globs); first with matches wins
  std::string render_file;        // file name pattern inside the chosen folder
  std::string paper_row;          // row of paper_tables.json's table_results ("" = none)
  Json paper_numbers;             // copied from paper_tables.json (null when none)
  std::string path;               // the spec file
  std::string sha256;             // of the spec file's bytes (part of the job's config hash)
  void Check() const;
};

// Folder of the spec files: $WSNERF_ADAPTERS, else the source tree's baselines_adapters/.
std::string DefaultAdapterSpecDir();
// Reads and validates one spec file (unknown keys, missing fields: UserError naming the key).
AdapterSpec ReadAdapterSpec(const std::string& path);
// <dir>/<name>.json (dir "" = DefaultAdapterSpecDir()); UserError listing the known ones.
AdapterSpec FindAdapterSpec(const std::string& name, const std::string& dir = "");
// Names of the spec files in dir, sorted.
std::vector<std::string> ListAdapterSpecs(const std::string& dir = "");

// Fills {placeholders} of `text` from `values`. shell_quote: values are single-quoted for
// /bin/sh unless written {key!raw}. An unknown placeholder is a UserError naming `context`.
std::string FillTemplate(const std::string& text, const std::map<std::string, std::string>& values,
                         bool shell_quote, const std::string& context);
// Render file name for one view ({index:03d}, {test:05d}, {name}).
std::string FillRenderName(const std::string& pattern, int index, int test, const std::string& name,
                           const std::string& context);
std::string QuoteShellWord(const std::string& s);

}  // namespace wsnerf
