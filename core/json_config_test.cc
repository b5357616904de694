#include "core/json_config.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "core/atomic_file.h"
#include "core/testing.h"

namespace wsnerf {
namespace {

// The XxxOptions pattern as every module uses it.
struct ExampleOptions {
  int iterations = 100;       // training steps
  double learning_rate = 1e-3;
  std::string method = "nerf";
  bool verbose = false;
  void Check() const {
    WSNERF_USER_CHECK(iterations > 0, "ExampleOptions.iterations must be > 0");
  }
  static ExampleOptions FromJson(const Json& j, const std::string& context) {
    ExampleOptions o;
    JsonObjectReader r(j, context);
    r.Read("iterations", &o.iterations);
    r.Read("learning_rate", &o.learning_rate);
    r.Read("method", &o.method);
    r.Read("verbose", &o.verbose);
    r.Finish();
    o.Check();
    return o;
  }
};

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

TEST(JsonConfigTest, DefaultsAndTypedReads) {
  ExampleOptions o = ExampleOptions::FromJson(Json::parse(R"({"iterations": 5})"), "cfg");
  EXPECT_EQ(o.iterations, 5);
  EXPECT_DOUBLE_EQ(o.learning_rate, 1e-3);
  o = ExampleOptions::FromJson(Json::parse(R"({"learning_rate": 2, "verbose": true})"), "cfg");
  EXPECT_DOUBLE_EQ(o.learning_rate, 2.0);
  EXPECT_TRUE(o.verbose);
}

TEST(JsonConfigTest, UnknownKeysAndWrongTypesNameTheKey) {
  EXPECT_NE(ErrorOf([] { ExampleOptions::FromJson(Json::parse(R"({"iteratons": 5})"), "c.json"); })
                .find("c.json: unknown key(s) 'iteratons'"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ExampleOptions::FromJson(Json::parse(R"({"iterations": 1.5})"), "c"); })
                .find("c.iterations: expected an integer"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ExampleOptions::FromJson(Json::parse(R"({"verbose": 1})"), "c"); })
                .find("c.verbose"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ExampleOptions::FromJson(Json::parse(R"({"method": 3})"), "c"); })
                .find("c.method: expected a string"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { ExampleOptions::FromJson(Json::parse(R"({"iterations": 0})"), "c"); })
                .find("iterations must be > 0"),
            std::string::npos);
  EXPECT_FALSE(ErrorOf([] { ExampleOptions::FromJson(Json::parse("[1]"), "c"); }).empty());
}

TEST(JsonConfigTest, NestedChildrenAndRequiredKeys) {
  Json j = Json::parse(R"({"trainer": {"steps": 3, "extra": 1}})");
  JsonObjectReader r(j, "run.json");
  JsonObjectReader child = r.Child("trainer");
  int steps = 0;
  child.Read("steps", &steps);
  EXPECT_EQ(steps, 3);
  EXPECT_NE(ErrorOf([&] { child.Finish(); }).find("run.json.trainer: unknown key(s) 'extra'"),
            std::string::npos);
  int missing = 0;
  EXPECT_THROW(r.Require("seed", &missing), UserError);
}

TEST(JsonConfigTest, OverridesFollowPathsAndTypes) {
  Json j = Json::parse(R"({"trainer": {"steps": 3, "lr": 0.1, "name": "a"}})");
  ApplyOverride(&j, "trainer.steps=7");
  ApplyOverride(&j, "trainer.lr=1");
  ApplyOverride(&j, "trainer.name=bad-nerf");
  EXPECT_EQ(j["trainer"]["steps"], 7);
  EXPECT_EQ(j["trainer"]["name"], "bad-nerf");
  EXPECT_THROW(ApplyOverride(&j, "trainer.stepz=7"), UserError);
  EXPECT_THROW(ApplyOverride(&j, "trainer.steps=abc"), UserError);
  EXPECT_THROW(ApplyOverride(&j, "noequals"), UserError);
  ApplyOverride(&j, "new.key=[1,2]", /*allow_new=*/true);
  EXPECT_EQ(j["new"]["key"].size(), 2u);
}

TEST(JsonConfigTest, FilesAreValidatedAndWrittenAtomically) {
  const std::string dir = testing::MakeTempDir("json");
  WriteJsonFile(dir + "/a.json", Json{{"x", 1}});
  EXPECT_EQ(ReadJsonFile(dir + "/a.json")["x"], 1);
  WriteFileAtomic(dir + "/bad.json", "{\"x\": ");
  try {
    ReadJsonFile(dir + "/bad.json");
    FAIL();
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/bad.json");
  }
  EXPECT_THROW(ReadJsonFile(dir + "/missing.json"), FileError);
  std::filesystem::remove_all(dir);
}

// Regression (core/json_config_fuzz.cc, datasets/scene_io_fuzz.cc): a number beyond double
// range made nlohmann throw out_of_range, which escaped as an internal error (exit code 1).
TEST(JsonConfigTest, NumbersOutOfRangeAreFileErrors) {
  const std::string dir = testing::MakeTempDir("json_range");
  WriteFileAtomic(dir + "/big.json", "{\"lr\": 11e1111111111111111111111111}");
  try {
    (void)ReadJsonFile(dir + "/big.json");
    FAIL() << "accepted";
  } catch (const FileError& e) {
    EXPECT_EQ(e.path(), dir + "/big.json");
    EXPECT_NE(std::string(e.what()).find("out of range"), std::string::npos) << e.what();
  }
  Json config = {{"lr", 1.0}};
  EXPECT_THROW(ApplyOverride(&config, "lr=1e999"), UserError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
