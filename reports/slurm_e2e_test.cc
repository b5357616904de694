// End to end on a real Slurm (SPEC section 8, `bench --slurm`): a single-node cluster of its
// own (munged, slurmctld and slurmd started by this test, everything in a temporary folder:
// config, munge key and socket, state, spool, logs; ports picked free, so a system Slurm or a
// second copy of this test is not disturbed) runs the submit.sh that `wsnerf bench --slurm`
// writes: the array (one task per job, %A_%a logs) and the afterany tables job. The tables it
// renders must equal those of the same matrix run locally (`bench`, then `tables`), byte for
// byte, and so must the renders. Every daemon started is stopped (and queued jobs cancelled)
// also when the test fails; they also get SIGTERM should this process die (PR_SET_PDEATHSIG).
//
// Needs root (slurmd runs jobs as their user, and this cluster's SlurmUser is root) and the
// Debian packages slurm-wlm and munge (ci/install_deps.sh): skipped with a message otherwise.
// About 1 min on 2 cores (tiny preset, 2 jobs of 100 iterations). ctest label `slurm`.
// Tried with Debian 12's slurm-wlm 22.05 and munge 0.5.15. SlurmdParameters=config_overrides
// keeps the node usable on a machine with less memory than the array's --mem=8G (memory is not a
// consumable resource here: CR_Core).

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "core/json_config.h"
#include "core/testing.h"

namespace wsnerf {
namespace {
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

using testing::Wsnerf;
using testing::ReadText;
std::string Tail(const std::string& path, size_t chars = 3000) {
  const std::string text = ReadText(path);
  return "--- " + path + ":\n" + (text.size() > chars ? text.substr(text.size() - chars) : text);
}

// The program's path from $PATH and the sbin folders (where Debian puts the daemons), or "".
std::string FindProgram(const std::string& name) {
  std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  path += ":/usr/local/sbin:/usr/sbin:/sbin";
  std::stringstream dirs(path);
  std::string d;
  while (std::getline(dirs, d, ':')) {
    if (d.empty()) continue;
    const fs::path p = fs::path(d) / name;
    if (access(p.c_str(), X_OK) == 0) return p.string();
  }
  return "";
}

// A TCP port nobody listens on now (the kernel's pick for port 0).
int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_ANY);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  int port = -1;
  if (bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0 &&
      getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) == 0)
    port = ntohs(addr.sin_port);
  close(fd);
  return port;
}

std::string ShortHostname() {
  char name[256] = {};
  gethostname(name, sizeof(name) - 1);
  std::string host = name;
  return host.substr(0, host.find('.'));
}

// Polls `done` every 0.5 s until it is true or `seconds` pass.
template <typename F>
bool WaitFor(double seconds, F done) {
  const auto deadline = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < deadline) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  return done();
}

// A single-node Slurm in `dir`; the destructor cancels its jobs and stops its daemons.
class LocalSlurm {
 public:
  explicit LocalSlurm(std::string dir) : dir_(std::move(dir)) {
    if (const char* old = std::getenv("SLURM_CONF")) old_conf_ = old;
  }
  LocalSlurm(const LocalSlurm&) = delete;
  LocalSlurm& operator=(const LocalSlurm&) = delete;
  ~LocalSlurm() { Stop(); }

  // Empty on success, else what went wrong (with the daemons' logs).
  std::string Start() {
    for (const char* sub : {"spool", "state", "log", "munge"}) fs::create_directories(dir_ + "/" + sub);
    const std::string key = dir_ + "/munge/munge.key";
    {
      std::ifstream random("/dev/urandom", std::ios::binary);
      std::string bytes(1024, '\0');
      random.read(bytes.data(), bytes.size());
      std::ofstream out(key, std::ios::binary);
      out << bytes;
    }
    fs::permissions(key, fs::perms::owner_read, fs::perm_options::replace);
    const std::string socket = dir_ + "/munge/sock";
    Launch({FindProgram("munged"), "--foreground", "--key-file=" + key, "--socket=" + socket,
            "--pid-file=" + dir_ + "/munge/pid", "--log-file=" + dir_ + "/munge/log",
            "--seed-file=" + dir_ + "/munge/seed"},
           dir_ + "/log/munged.out");
    if (!WaitFor(20, [&] { return fs::exists(socket); }))
      return "munged did not create its socket\n" + Tail(dir_ + "/log/munged.out") +
             Tail(dir_ + "/munge/log");

    const int ctld_port = FreePort();
    int slurmd_port = FreePort();
    for (int k = 0; k < 10 && slurmd_port == ctld_port; ++k) slurmd_port = FreePort();
    if (ctld_port <= 0 || slurmd_port <= 0 || ctld_port == slurmd_port) return "no free ports";
    const std::string host = ShortHostname();
    const int cpus = std::max(2, static_cast<int>(std::thread::hardware_concurrency()));
    conf_ = dir_ + "/slurm.conf";
    std::ofstream conf(conf_);
    conf << "ClusterName=wsnerfe2e\n"
         << "SlurmctldHost=" << host << "(127.0.0.1)\n"
         << "AuthType=auth/munge\nAuthInfo=socket=" << socket << "\nCryptoType=crypto/munge\n"
         << "SlurmUser=root\nSlurmdUser=root\n"
         << "SlurmctldPort=" << ctld_port << "\nSlurmdPort=" << slurmd_port << "\n"
         << "StateSaveLocation=" << dir_ << "/state\nSlurmdSpoolDir=" << dir_ << "/spool\n"
         << "SlurmctldPidFile=" << dir_ << "/slurmctld.pid\nSlurmdPidFile=" << dir_ << "/slurmd.pid\n"
         << "SlurmctldLogFile=" << dir_ << "/log/slurmctld.log\n"
         << "SlurmdLogFile=" << dir_ << "/log/slurmd.log\n"
         << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
         << "SchedulerType=sched/backfill\nSelectType=select/cons_tres\n"
         << "SelectTypeParameters=CR_Core\nReturnToService=2\nMpiDefault=none\n"
         << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
         // the node as configured, not as measured: the array asks for --mem=8G
         << "SlurmdParameters=config_overrides\n"
         << "NodeName=" << host << " NodeAddr=127.0.0.1 CPUs=" << cpus
         << " RealMemory=16384 State=UNKNOWN\n"
         << "PartitionName=debug Nodes=" << host << " Default=YES MaxTime=INFINITE State=UP\n";
    conf.close();
    setenv("SLURM_CONF", conf_.c_str(), 1);  // sbatch, squeue, sinfo and scancel read it
    Launch({FindProgram("slurmctld"), "-D", "-f", conf_}, dir_ + "/log/slurmctld.out");
    Launch({FindProgram("slurmd"), "-D", "-f", conf_}, dir_ + "/log/slurmd.out");
    std::string state;
    if (!WaitFor(60, [&] {
          state = testing::RunCommand("sinfo -h -o %T").output;
          return state.find("idle") != std::string::npos;
        }))
      return "the node is not idle after 60 s (sinfo: " + state + ")\n" + Logs();
    return "";
  }

  std::string Logs() const {
    return Tail(dir_ + "/log/slurmctld.log") + Tail(dir_ + "/log/slurmd.log") +
           Tail(dir_ + "/log/slurmctld.out") + Tail(dir_ + "/log/slurmd.out");
  }

  void Stop() {
    if (!conf_.empty() && !pids_.empty()) {
      testing::RunCommand("scancel --quiet --user=root");
      WaitFor(15, [] { return testing::RunCommand("squeue -h").output.empty(); });
    }
    // slurmd, slurmctld, then munged: SIGTERM, SIGKILL after 10 s.
    for (auto it = pids_.rbegin(); it != pids_.rend(); ++it) {
      kill(*it, SIGTERM);
      int status = 0;
      const bool gone = WaitFor(10, [&] { return waitpid(*it, &status, WNOHANG) == *it; });
      if (!gone) {
        kill(*it, SIGKILL);
        waitpid(*it, &status, 0);
      }
    }
    pids_.clear();
    if (!conf_.empty()) {
      if (old_conf_) setenv("SLURM_CONF", old_conf_->c_str(), 1);
      else unsetenv("SLURM_CONF");
      conf_.clear();
    }
  }

 private:
  // Starts a daemon in the foreground as a child, output to `log`.
  void Launch(std::vector<std::string> args, const std::string& log) {
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const pid_t parent = getpid();
    const pid_t pid = fork();
    if (pid == 0) {
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(127);
      const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      const int null = open("/dev/null", O_RDONLY);
      if (fd >= 0) {
        dup2(fd, 1);
        dup2(fd, 2);
      }
      if (null >= 0) dup2(null, 0);
      execv(argv[0], argv.data());
      _exit(127);
    }
    if (pid > 0) pids_.push_back(pid);
  }

  std::string dir_;
  std::string conf_;
  std::optional<std::string> old_conf_;
  std::vector<pid_t> pids_;
};

TEST(SlurmE2eTest, ArrayAndItsTablesJobMatchALocalRun) {
  if (getuid() != 0)
    GTEST_SKIP() << "needs root: this test runs its own munged, slurmctld and slurmd as root";
  std::string missing;
  for (const char* p : {"munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo", "scancel"})
    if (FindProgram(p).empty()) missing += std::string(missing.empty() ? "" : ", ") + p;
  if (!missing.empty())
    GTEST_SKIP() << "Slurm is not installed (missing " << missing
                 << "; Debian: apt-get install slurm-wlm munge, as ci/install_deps.sh does)";

  const std::string dir = testing::MakeTempDir("slurm_e2e");
  auto r = Wsnerf("generate --preset tiny --split motion --train-scenes 0 --no-preview --quiet "
                  "--out " + dir + "/data");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const Json matrix = {{"name", "se"},
                       {"preset", "tiny"},
                       {"datasets", {{{"name", "motion"}, {"root", "motion/test"}}}},
                       {"methods", {"sharp-oracle", "nerf"}},
                       {"seeds", {0}},
                       {"overrides", {"iterations=100"}}};
  WriteJsonFile(dir + "/se.json", matrix);

  LocalSlurm slurm(dir + "/slurm");
  const std::string error = slurm.Start();
  ASSERT_EQ(error, "");

  // Two CPUs per task: each task trains with 2 threads, as the local run below.
  r = Wsnerf("bench " + dir + "/se.json --data-root " + dir + "/data --runs " + dir +
             "/slurm_runs --slurm --slurm-cpus 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string scripts = dir + "/slurm_runs/se/slurm";
  ASSERT_TRUE(fs::exists(scripts + "/submit.sh")) << r.output;
  r = testing::RunCommand("bash " + scripts + "/submit.sh");
  ASSERT_EQ(r.exit_code, 0) << r.output << slurm.Logs();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.output, m, std::regex("submitted array ([0-9]+)"))) << r.output;
  const std::string array = m[1];

  // Until the queue is empty: the array, then the tables job that waited for it (afterany).
  std::string queue;
  const bool drained = WaitFor(300, [&] {
    queue = testing::RunCommand("squeue -h -o '%i %j %T %r'").output;
    return queue.empty() || queue.find("DependencyNeverSatisfied") != std::string::npos;
  });
  const std::string logs = scripts + "/logs/";
  const std::string job_logs = Tail(logs + array + "_0.out") + Tail(logs + array + "_1.out");
  ASSERT_TRUE(drained && queue.empty()) << "squeue:\n" << queue << job_logs << slurm.Logs();
  // One log per array task (%A_%a), each ran its own job.
  EXPECT_NE(ReadText(logs + array + "_0.out").find("sharp-oracle/seed0"), std::string::npos) << job_logs;
  EXPECT_NE(ReadText(logs + array + "_1.out").find("nerf/seed0"), std::string::npos) << job_logs;
  const std::string slurm_tables = dir + "/slurm_runs/se/tables";
  ASSERT_TRUE(fs::exists(slurm_tables + "/table1.csv")) << job_logs << slurm.Logs();
  EXPECT_TRUE(fs::exists(slurm_tables + "/report.html"));
  slurm.Stop();

  // The same matrix, locally.
  r = Wsnerf("bench " + dir + "/se.json --data-root " + dir + "/data --runs " + dir +
             "/local_runs --threads-per-job 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = Wsnerf("tables " + dir + "/local_runs/se --out " + dir + "/local_tables");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* table : {"table1.csv", "table1.md", "table2.csv", "per_scene.md"}) {
    const std::string got = ReadText(slurm_tables + "/" + table);
    EXPECT_FALSE(got.empty()) << table;
    EXPECT_EQ(got, ReadText(dir + "/local_tables/" + table)) << table;
  }
  for (const char* method : {"sharp-oracle", "nerf"}) {
    const std::string run = std::string("/se/motion/scene000/") + method + "/seed0/results.json";
    const Json a = ReadJsonFile(dir + "/slurm_runs" + run), b = ReadJsonFile(dir + "/local_runs" + run);
    EXPECT_EQ(a["sha256"]["renders"], b["sha256"]["renders"]) << method;
  }
  if (!::testing::Test::HasFailure()) fs::remove_all(dir);
}

}  // namespace
}  // namespace wsnerf
