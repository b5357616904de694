#pragma once
// A scene folder whose poses COLMAP estimated (SPEC 3.3), made once per scene content: what a
// matrix dataset with "poses": "colmap" trains on (reports/runner.h), as the paper's real
// captures were posed.
//
// PrepareColmapScene(SCENE, CACHE) runs RunColmap (mode blurry: the blurry training views and
// every sharp test view that has an image, one reconstruction) and writes
//   CACHE/<scene>-<key12>/   blur/, nv/, images_test/ (copies of the scene's images), hold=<k>,
//                            poses_bounds.npy and transforms.json with the estimated poses,
//                            colmap/ (sparse/0 in COLMAP's frame, colmap_log.txt) and
//                            wsnerf_poses.json (the record below), written last.
// key12 = the first 12 hex digits of ColmapSceneKey: sha256 over every image file the stage
// reads or copies (blurry, sharp test, sharp GT of training views), the scene's own pose files
// and the COLMAP options, so that a rerun on the same content reuses the folder and any change
// makes a new one. The folder is made in CACHE/.tmp-* and renamed into place (a killed run
// leaves nothing that looks done); concurrent preparers of one scene (Slurm array tasks)
// serialise on CACHE/<scene>-<key12>.lock (flock), and a lost rename race reuses the winner's.
//
// Frame and test views. When the scene has poses of its own ("given": the generator's exact
// poses, or poses shipped with a capture), the estimate is aligned to them with the robust
// Sim(3) fit of `wsnerf colmap --gt` and written in their frame with the scene's own near/far
// bounds: training and registered test views carry estimated poses (relative geometry from
// COLMAP), ATE and rotation error are recorded, and test views without an image (the real-like
// split: no-reference metrics) take their given pose with COLMAP's intrinsics, since they have
// nothing to register. Without given poses the folder is in COLMAP's frame with its depth bounds.
//
// Registration failures: every view that has an image must register. When some do not (or the
// mapper makes no model), the outcome is "failed" with an error naming them ("colmap: 3 of 34
// views did not register: 003, 010, 017"); the failure is cached too (the folder then holds
// only wsnerf_poses.json and colmap/colmap_log.txt), so a rerun reports it without running
// COLMAP again: delete the folder to retry. An error of the colmap program itself (a step that
// exits non-zero, a scene that cannot be read) is a failure that is not cached. A missing colmap
// program is a UserError (thrown).

#include <string>

#include "core/json_config.h"
#include "datasets/colmap_runner.h"

namespace wsnerf {

// The record in every estimated-pose folder (and copied by `wsnerf train` into results.json
// as "poses"; a scene without one records {"source": "given"}).
inline constexpr const char* kPosesRecordFile = "wsnerf_poses.json";

struct ColmapSceneOptions {
  // The program, camera model, threads and mapper reruns. mode must be "blurry" and
  // include_nv true (the test views are registered with the training views); workspace,
  // output_dir and write_outputs are set by PrepareColmapScene.
  ColmapRunOptions colmap;
  // Only look the cache up: outcome kMissing when it has no folder for this content.
  bool lookup_only = false;
  void Check() const;
};

enum class ColmapSceneState {
  kMade,     // COLMAP ran now
  kCached,   // an earlier run's folder
  kFailed,   // see error
  kMissing,  // lookup_only and nothing cached
};

struct ColmapSceneOutcome {
  ColmapSceneState state = ColmapSceneState::kFailed;
  bool Ok() const { return state == ColmapSceneState::kMade || state == ColmapSceneState::kCached; }
  std::string key;        // ColmapSceneKey (64 hex digits; empty when it could not be computed)
  std::string cache_dir;  // CACHE/<scene>-<key12>
  std::string scene_dir;  // the scene to train on (== cache_dir when Ok())
  std::string error;      // state kFailed: why (one line)
  Json record;            // wsnerf_poses.json (Ok() or a cached failure)
  double seconds = 0;     // time spent here (COLMAP included)
};

// sha256 (hex) of what the stage depends on (see above). FileError when the scene cannot be read.
std::string ColmapSceneKey(const std::string& scene_dir, const ColmapSceneOptions& options);

// Returns the outcome; throws only for a missing colmap program (UserError) or a cache folder
// that cannot be written.
ColmapSceneOutcome PrepareColmapScene(const std::string& scene_dir, const std::string& cache_root,
                                      const ColmapSceneOptions& options);

// scene_dir/wsnerf_poses.json when it exists and parses, else {"source": "given"}.
Json ReadPosesRecord(const std::string& scene_dir);

}  // namespace wsnerf
