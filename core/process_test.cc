#include "core/process.h"

#include <gtest/gtest.h>

#include <string>

namespace wsnerf {
namespace {

TEST(ProcessTest, CapturesStandardOutputAndTheExitStatus) {
  ProcessResult r = RunCommandCapture("printf 'one\\ntwo\\n'");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.output, "one\ntwo\n");  // trailing newline kept
  r = RunCommandCapture("echo partial; exit 3");
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.output, "partial\n");
}

TEST(ProcessTest, OutputIsBinarySafeAndUnbounded) {
  ProcessResult r = RunCommandCapture("printf 'a\\000b'");
  EXPECT_EQ(r.output, std::string("a\0b", 3));
  // Several times the read buffer, so the loop must keep reading until end of file.
  r = RunCommandCapture("head -c 100000 /dev/zero | tr '\\000' x");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.output, std::string(100000, 'x'));
}

TEST(ProcessTest, StandardErrorIsInheritedCapturedOrDiscarded) {
  const std::string both = "{ echo out; echo err >&2; }";
  EXPECT_EQ(RunCommandCapture(both).output, "out\n");  // "err" goes to this test's stderr
  EXPECT_EQ(RunCommandCapture(both, StderrTo::kOutput).output, "out\nerr\n");
  EXPECT_EQ(RunCommandCapture(both, StderrTo::kDiscard).output, "out\n");
  // Appended to the line, the redirection reaches its last command only ("first" goes to this
  // test's stderr).
  EXPECT_EQ(RunCommandCapture("echo first >&2; sh -c 'echo second >&2'", StderrTo::kOutput).output,
            "second\n");
}

TEST(ProcessTest, MissingProgramAndSignalsFollowTheShellConvention) {
  ProcessResult r = RunCommandCapture("wsnerf-no-such-program-xyz", StderrTo::kOutput);
  EXPECT_EQ(r.exit_code, 127);
  EXPECT_NE(r.output.find("wsnerf-no-such-program-xyz"), std::string::npos);  // the shell says so
  // The shell kills itself: 128 + SIGTERM (15), as `$?` would say.
  r = RunCommandCapture("echo before; kill -TERM $$; echo after");
  EXPECT_EQ(r.exit_code, 128 + 15);
  EXPECT_EQ(r.output, "before\n");
}

}  // namespace
}  // namespace wsnerf
