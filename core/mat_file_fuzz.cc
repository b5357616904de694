// libFuzzer target: MAT v5 files through our framing check and libmatio (ListMatVariables, then
// ReadMatMatrix of every listed variable and of a name that is absent).
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/fuzz_input.h"
#include "core/mat_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = wsnerf::fuzz::WriteScratch("input.mat", data, size);
  try {
    for (const std::string& name : wsnerf::ListMatVariables(path)) {
      try {
        Eigen::MatrixXd m = wsnerf::ReadMatMatrix(path, name);
        (void)m.sum();
      } catch (const wsnerf::UserError&) {
      }
    }
    (void)wsnerf::ReadMatMatrix(path, "mu_prisparam");
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
