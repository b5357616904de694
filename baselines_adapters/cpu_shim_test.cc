// baselines_adapters/cpu_shim.py's checks before it runs anything (python3 only, no torch): a
// missing module exits 2 naming the module and the Debian package that provides it, and the
// official script never starts; a script that is not in the repository exits 2 naming it. What
// the shim does to a torch program (CUDA calls on the CPU, tensorboardX, LPIPS) needs Debian's
// python3-torch: official_code_external_test.cc (label external).

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

std::string Shim() { return std::string(WSNERF_SOURCE_DIR) + "/baselines_adapters/cpu_shim.py"; }
bool Has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

class CpuShimTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (testing::RunCommand("python3 --version").exit_code != 0) GTEST_SKIP() << "no python3";
    dir_ = testing::MakeTempDir("cpu_shim");
    // An "official program" that leaves a mark when it runs.
    WriteFileAtomic(dir_ + "/repo/train.py", "open('ran', 'w').write('yes')\n");
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  std::string dir_;
};

TEST_F(CpuShimTest, MissingModuleExitsTwoNamingItsDebianPackageAndRunsNothing) {
  const auto r = testing::RunCommand("python3 " + Shim() + " --record " + dir_ + "/rec.json" +
                                     " --require json=python3-minimal" +
                                     " --require wsnerf_no_such_module=python3-wsnerf-none -- " +
                                     dir_ + "/repo train.py --config x.txt");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  for (const char* part : {"Python module 'wsnerf_no_such_module' is missing",
                           "Debian package: python3-wsnerf-none", "install_deps.sh --external"})
    EXPECT_TRUE(Has(r.output, part)) << part << "\n" << r.output;
  EXPECT_FALSE(Has(r.output, "'json'")) << r.output;  // present modules are not reported
  EXPECT_FALSE(fs::exists(dir_ + "/repo/ran"));
  EXPECT_FALSE(fs::exists(dir_ + "/rec.json"));
}

TEST_F(CpuShimTest, ScriptOutsideTheRepositoryExitsTwoNamingIt) {
  const auto r = testing::RunCommand("python3 " + Shim() + " -- " + dir_ + "/repo run_nerf.py");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_TRUE(Has(r.output, dir_ + "/repo/run_nerf.py: no such file")) << r.output;
}

}  // namespace
}  // namespace wsnerf
