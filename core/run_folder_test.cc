#include "core/run_folder.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <functional>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/logging.h"
#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;

Json HashedConfig(int iterations) {
  Json config = {{"iterations", iterations}};
  config["config_hash"] = ConfigHash(config);
  return config;
}

RunFolderOptions Options() {
  RunFolderOptions o;
  o.entries = {"config.json", "results.json", "checkpoints"};
  o.offers_overwrite = true;
  o.offers_supersede = true;
  return o;
}

// A run of `config` as a job leaves it: config.json, a checkpoint and results.json.
void FinishRun(const std::string& dir, const Json& config, const RunFolderOptions& o) {
  ClaimRunFolder(dir, config, o);
  WriteFileAtomic(dir + "/checkpoints/state.pt", "weights");
  WriteJsonFile(RunResultsPath(dir), Json{{"config_hash", config["config_hash"]}});
}

std::string Message(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.what();
  }
  return "";
}

TEST(RunFolderTest, TheHashLeavesOutItselfAndCoversEverythingElse) {
  const Json a = HashedConfig(3);
  EXPECT_EQ(a["config_hash"], ConfigHash(a));
  EXPECT_EQ(ConfigHash(a), ConfigHash(Json{{"iterations", 3}}));
  EXPECT_NE(ConfigHash(a), ConfigHash(HashedConfig(4)));
}

TEST(RunFolderTest, DoneWhenResultsCarryTheSameHash) {
  const std::string dir = testing::MakeTempDir("run_folder_done");
  const Json config = HashedConfig(3);
  const std::string hash = config["config_hash"];
  EXPECT_FALSE(RunIsDone(dir, hash));  // no results.json
  ClaimRunFolder(dir, config, Options());
  EXPECT_FALSE(RunIsDone(dir, hash));  // config alone: started, not done
  FinishRun(dir, config, Options());
  EXPECT_TRUE(RunIsDone(dir, hash));
  EXPECT_EQ(ReadDoneResults(dir, hash)->at("config_hash"), hash);
  EXPECT_FALSE(RunIsDone(dir, ConfigHash(HashedConfig(4))));   // another config's results
  WriteFileAtomic(RunResultsPath(dir), "{\"config_hash\": ");  // unreadable
  EXPECT_FALSE(ReadDoneResults(dir, hash).has_value());
  WriteFileAtomic(RunResultsPath(dir), "[1, 2]");  // not an object
  EXPECT_FALSE(RunIsDone(dir, hash));
  fs::remove_all(dir);
}

TEST(RunFolderTest, AnotherConfigIsRefusedNamingTheWaysOut) {
  const std::string dir = testing::MakeTempDir("run_folder_refuse");
  RunFolderOptions o = Options();
  FinishRun(dir, HashedConfig(3), o);
  const Json other = HashedConfig(4);
  const std::string old_hash = HashedConfig(3)["config_hash"];
  const std::string message = Message([&] { ClaimRunFolder(dir, other, o); });
  EXPECT_EQ(message, dir + ": holds a run with a different config (hash " + old_hash.substr(0, 12) +
                         " vs " + other["config_hash"].get<std::string>().substr(0, 12) +
                         "); choose another --out, pass --supersede to move it into superseded/ "
                         "or --overwrite to discard it");
  o.kind = "train-deblur run";
  o.offers_supersede = false;
  EXPECT_NE(Message([&] {
              ClaimRunFolder(dir, other, o);
            }).find("holds a train-deblur run with a different config"),
            std::string::npos);
  EXPECT_NE(Message([&] {
              ClaimRunFolder(dir, other, o);
            }).find("); choose another --out or pass --overwrite to discard it"),
            std::string::npos);
  o.offers_supersede = true;
  o.offers_overwrite = false;
  EXPECT_NE(Message([&] {
              ClaimRunFolder(dir, other, o);
            }).find("); choose another --out or pass --supersede to move it into superseded/"),
            std::string::npos);
  // Refused: nothing was touched.
  EXPECT_TRUE(RunIsDone(dir, old_hash));
  EXPECT_TRUE(fs::exists(dir + "/checkpoints/state.pt"));
  // A flag the caller does not offer is a programming error.
  o.overwrite = true;
  EXPECT_THROW(ClaimRunFolder(dir, other, o), std::logic_error);
  fs::remove_all(dir);
}

TEST(RunFolderTest, OverwriteRemovesTheRunsEntriesOnly) {
  const std::string dir = testing::MakeTempDir("run_folder_overwrite");
  RunFolderOptions o = Options();
  FinishRun(dir, HashedConfig(3), o);
  WriteFileAtomic(dir + "/notes.txt", "kept");
  const Json other = HashedConfig(4);
  o.overwrite = true;
  o.supersede = true;  // overwrite wins
  ClaimRunFolder(dir, other, o);
  EXPECT_FALSE(fs::exists(dir + "/checkpoints"));
  EXPECT_FALSE(fs::exists(RunResultsPath(dir)));
  EXPECT_FALSE(fs::exists(dir + "/" + kSupersededFolder));
  EXPECT_TRUE(fs::exists(dir + "/notes.txt"));
  EXPECT_EQ(ReadJsonFile(RunConfigPath(dir)), other);
  fs::remove_all(dir);
}

TEST(RunFolderTest, SupersedeMovesTheRunUnderItsHash) {
  const std::string dir = testing::MakeTempDir("run_folder_supersede");
  RunFolderOptions o = Options();
  o.supersede = true;
  const Json first = HashedConfig(3);
  FinishRun(dir, first, o);
  ClaimRunFolder(dir, HashedConfig(4), o);
  const std::string kept =
      dir + "/superseded/" + first["config_hash"].get<std::string>().substr(0, 12);
  EXPECT_TRUE(fs::exists(kept + "/checkpoints/state.pt"));
  EXPECT_TRUE(RunIsDone(kept, first["config_hash"]));
  EXPECT_EQ(ReadJsonFile(RunConfigPath(dir)), HashedConfig(4));
  EXPECT_FALSE(fs::exists(RunResultsPath(dir)));
  // The same old config again (its place taken): "-2".
  WriteJsonFile(RunConfigPath(dir), first);
  ClaimRunFolder(dir, HashedConfig(5), o);
  EXPECT_TRUE(fs::exists(kept + "-2/config.json"));
  // A config.json without a hash goes to superseded/unknown.
  WriteFileAtomic(RunConfigPath(dir), "not json");
  ClaimRunFolder(dir, HashedConfig(6), o);
  EXPECT_TRUE(fs::exists(dir + "/superseded/unknown/config.json"));
  fs::remove_all(dir);
}

TEST(RunFolderTest, TheSameConfigIsKeptAndRewrittenOnlyWhenAsked) {
  const std::string dir = testing::MakeTempDir("run_folder_same");
  RunFolderOptions o = Options();  // no overwrite/supersede: the same config needs none
  const Json config = HashedConfig(3);
  FinishRun(dir, config, o);
  Json marked = config;
  marked["note"] = "written by hand";  // a config.json with this hash counts as this config
  marked["config_hash"] = config["config_hash"];
  WriteJsonFile(RunConfigPath(dir), marked);
  o.rewrite_same_config = false;
  ClaimRunFolder(dir, config, o);
  EXPECT_EQ(ReadJsonFile(RunConfigPath(dir)), marked);
  o.rewrite_same_config = true;
  ClaimRunFolder(dir, config, o);
  EXPECT_EQ(ReadJsonFile(RunConfigPath(dir)), config);
  EXPECT_TRUE(RunIsDone(dir, config["config_hash"]));  // a resumed run keeps its files
  EXPECT_TRUE(fs::exists(dir + "/checkpoints/state.pt"));
  fs::remove_all(dir);
}

TEST(RunFolderTest, TheLogFileLastsAsLongAsItsOwner) {
  const std::string dir = testing::MakeTempDir("run_folder_log");
  {
    const RunLogFile log(dir);
    LogInfo("inside");
  }
  LogInfo("outside");
  const std::string text = ReadFileToString(dir + "/log.txt");
  EXPECT_NE(text.find("inside"), std::string::npos);
  EXPECT_EQ(text.find("outside"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
