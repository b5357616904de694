// libFuzzer target: matrix files (ReadMatrixFile: JSON, the strict reader, MatrixSpec::Check,
// then the round trip through MatrixToJson). Job resolution is left out: it lists folders that
// the input names, anywhere on the machine.
#include <cstddef>
#include <cstdint>
#include <string>

#include "core/error.h"
#include "core/fuzz_input.h"
#include "reports/matrix.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = wsnerf::fuzz::WriteScratch("matrix.json", data, size);
  try {
    wsnerf::MatrixSpec spec = wsnerf::ReadMatrixFile(path, wsnerf::fuzz::ScratchDir());
    wsnerf::MatrixSpec again =
        wsnerf::ParseMatrix(wsnerf::MatrixToJson(spec), path, wsnerf::fuzz::ScratchDir());
    if (again.methods != spec.methods || again.seeds != spec.seeds) __builtin_trap();
  } catch (const wsnerf::UserError&) {
  }
  return 0;
}
