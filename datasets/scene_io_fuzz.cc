// libFuzzer target: the pose files of datasets/scene_io: byte 0 picks poses_bounds.npy (even;
// ReadPosesBounds) or transforms.json (odd; ReadTransformsJson); the rest is the file.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/fuzz_input.h"
#include "datasets/scene_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  try {
    if (data[0] % 2 == 0) {
      const std::string path = wsnerf::fuzz::WriteScratch("poses_bounds.npy", data + 1, size - 1);
      wsnerf::PosesBoundsFile pb = wsnerf::ReadPosesBounds(path);
      for (const wsnerf::Camera& c : pb.cameras) c.Check();
    } else {
      const std::string path = wsnerf::fuzz::WriteScratch("transforms.json", data + 1, size - 1);
      wsnerf::TransformsFile tj = wsnerf::ReadTransformsJson(path);
      for (const wsnerf::TransformsFrame& f : tj.frames) f.camera.Check();
    }
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
