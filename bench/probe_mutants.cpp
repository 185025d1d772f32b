// probe_mutants: the outside tester's probe of issue 39, kept. Mutates a valid hairstyle file in each format
// (bit flips, exponent flips, truncations, huge counts, garbage), runs the tools that read hair files on
// every mutant (`haar_data info`, `convert`, `import`, `haar_render`, `haar_edit`) under a memory limit and
// a time limit, and counts what a hostile file must never cause: out-of-memory, hangs, crashes, failures
// that are not one line naming the file, and output left by a failed run.
// `probe_mutants --help` for options; the figures go to docs/robustness.md.
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include "haar/core/app.h"
#include "haar/core/atomic_file.h"
#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/io/io_util.h"

namespace fs = std::filesystem;
using namespace haar;

namespace {

struct Outcome {
  enum Kind { Accepted, CleanError, NotOneLine, OutOfMemory, Hang, Crash, PartialOutput } kind;
  std::string detail;
};

const char* kind_name(Outcome::Kind k) {
  static const char* names[] = {"accepted", "clean error", "not one line", "out of memory", "hang", "crash", "partial output"};
  return names[k];
}

void write_bytes(const fs::path& p, const std::string& s) {
  write_file_atomic(p, [&](std::ostream& out) { out.write(s.data(), static_cast<std::streamsize>(s.size())); }, false);
}

// A uniform index in [0, n).
std::size_t below(Rng& rng, std::size_t n) { return n ? static_cast<std::size_t>(rng() % n) : 0; }

// One mutation of `bytes`, of kind `kind` (0..4); returns its description.
std::string mutate(std::string& bytes, int kind, Rng& rng) {
  if (bytes.empty()) return "empty";
  switch (kind) {
    case 0: {  // bit flips
      const int flips = 1 + static_cast<int>(below(rng, 8));
      for (int i = 0; i < flips; ++i) bytes[below(rng, bytes.size())] ^= static_cast<char>(1 << below(rng, 8));
      return std::to_string(flips) + " bit flips";
    }
    case 1: {  // a float's exponent: 1e38, NaN, denormals
      const std::size_t at = below(rng, bytes.size() / 4) * 4 + 3;
      if (at < bytes.size()) bytes[at] ^= static_cast<char>(0x40 | (1 << below(rng, 7)));
      return "exponent flip at " + std::to_string(at);
    }
    case 2: {  // truncation
      const std::size_t keep = below(rng, bytes.size());
      bytes.resize(keep);
      return "truncated to " + std::to_string(keep);
    }
    case 3: {  // a huge count: binary words, or a number in a text header
      static const std::uint32_t huge[] = {0x7fffffffu, 0xffffffffu, 0x40000000u, 0x00ffffffu, 0x80000000u};
      const std::uint32_t v = huge[below(rng, 5)];
      const std::size_t digit = bytes.find_first_of("0123456789", below(rng, std::min<std::size_t>(bytes.size(), 512)));
      if (below(rng, 2) && digit != std::string::npos) {
        std::size_t end = digit;
        while (end < bytes.size() && std::isdigit(static_cast<unsigned char>(bytes[end]))) ++end;
        bytes.replace(digit, end - digit, std::to_string(v) + "00000");
        return "text number at " + std::to_string(digit) + " set huge";
      }
      const std::size_t at = below(rng, std::min<std::size_t>(bytes.size(), 1024) / 4) * 4;
      if (at + 4 <= bytes.size()) std::memcpy(&bytes[at], &v, 4);
      return "word at " + std::to_string(at) + " set to " + std::to_string(v);
    }
    default: {  // garbage over a range
      const std::size_t at = below(rng, bytes.size()), n = 1 + below(rng, std::min<std::size_t>(256, bytes.size() - at));
      for (std::size_t i = 0; i < n; ++i) bytes[at + i] = static_cast<char>(rng());
      return std::to_string(n) + " garbage bytes at " + std::to_string(at);
    }
  }
}

// Runs argv with stdout and stderr to files, under an address-space limit and a wall-clock limit.
struct RunResult {
  int status = 0;
  bool timed_out = false;
  std::string err;
};

RunResult run_limited(const std::vector<std::string>& argv, const fs::path& err_file, double gib, double seconds) {
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    const rlim_t bytes = static_cast<rlim_t>(gib * 1073741824.0);
    const rlimit lim{bytes, bytes};
    setrlimit(RLIMIT_AS, &lim);
    const int null = open("/dev/null", O_WRONLY);
    const int err = open(err_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    dup2(null, 1);
    dup2(err, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    execv(args[0], args.data());
    _exit(127);
  }
  RunResult r;
  const auto t0 = std::chrono::steady_clock::now();
  while (true) {
    const pid_t done = waitpid(pid, &r.status, WNOHANG);
    if (done == pid) break;
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds) {
      kill(pid, SIGKILL);
      waitpid(pid, &r.status, 0);
      r.timed_out = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  r.err = io::load_file(err_file);
  return r;
}

Outcome classify(const RunResult& r, const fs::path& input, const fs::path& output) {
  if (r.timed_out) return {Outcome::Hang, ""};
  if (WIFSIGNALED(r.status)) return {Outcome::Crash, "signal " + std::to_string(WTERMSIG(r.status))};
  const int code = WEXITSTATUS(r.status);
  // Reported cleanly or not, work sized beyond the input is what the probe looks for.
  if (r.err.find("bad_alloc") != std::string::npos || r.err.find("can't allocate") != std::string::npos ||
      r.err.find("out of memory") != std::string::npos)
    return {Outcome::OutOfMemory, r.err.substr(0, r.err.find('\n'))};
  if (code == 0) return {Outcome::Accepted, ""};
  if (!output.empty() && fs::exists(output)) return {Outcome::PartialOutput, output.string()};
  // The error is the last line; warnings before it are allowed, but the error itself is one line.
  std::string last = r.err;
  while (!last.empty() && last.back() == '\n') last.pop_back();
  const std::size_t nl = last.rfind('\n');
  if (nl != std::string::npos) last = last.substr(nl + 1);
  if (code >= 1 && code <= 4 && last.find("error:") != std::string::npos && last.find(input.string()) != std::string::npos)
    return {Outcome::CleanError, ""};
  return {Outcome::NotOneLine, "exit " + std::to_string(code) + ": " + last.substr(0, 200)};
}

// Every numeric scalar of `node`, as dotted paths.
void numeric_keys(const YAML::Node& node, const std::string& prefix, std::vector<std::string>& out) {
  if (node.IsMap()) {
    for (const auto& kv : node) numeric_keys(kv.second, prefix + (prefix.empty() ? "" : ".") + kv.first.as<std::string>(), out);
  } else if (node.IsSequence()) {
    out.push_back(prefix);  // a list of sizes (channel_mult): mutated as a whole
  } else if (node.IsScalar()) {
    double v = 0;
    if (YAML::convert<double>::decode(node, v)) out.push_back(prefix);
  }
}

YAML::Node at_path(YAML::Node root, const std::string& path) {
  YAML::Node n = root;
  std::size_t begin = 0;
  while (true) {
    const std::size_t dot = path.find('.', begin);
    n.reset(n[path.substr(begin, dot == std::string::npos ? std::string::npos : dot - begin)]);
    if (dot == std::string::npos) return n;
    begin = dot + 1;
  }
}

// Each numeric key of a model directory's model.yaml set to large values, through `haar_sample`.
int probe_model(const std::string& tool, const fs::path& model, const fs::path& dir, double gib, double seconds) {
  const YAML::Node original = YAML::LoadFile((model / "model.yaml").string());
  std::vector<std::string> keys;
  numeric_keys(original, "", keys);
  const std::vector<std::string> values{"4096", "65536", "2147483647", "1e12", "-1"};
  std::map<Outcome::Kind, int> counts;
  int bad = 0;
  for (const auto& key : keys) {
    for (const auto& value : values) {
      const fs::path mut = dir / "model";
      fs::remove_all(mut);
      fs::create_directories(mut);
      for (const auto& e : fs::directory_iterator(model))
        if (e.path().filename() != "model.yaml") fs::create_symlink(fs::absolute(e.path()), mut / e.path().filename());
      YAML::Node root = YAML::Clone(original);
      YAML::Node n = at_path(root, key);
      if (n.IsSequence()) {
        YAML::Node list;
        for (std::size_t i = 0; i < n.size(); ++i) list.push_back(i + 1 == n.size() ? value : n[i].as<std::string>());
        n = list;
      } else {
        n = value;
      }
      write_bytes(mut / "model.yaml", YAML::Dump(root) + "\n");
      const fs::path out = dir / "sample", err = dir / "stderr.txt";
      fs::remove_all(out);
      const RunResult r = run_limited({tool, "--threads", "1", "--model", mut.string(), "-p", "long wavy hair", "--steps", "2",
                                       "--strands", "200", "--formats", "data", "-o", out.string()},
                                      err, gib, seconds);
      Outcome o = classify(r, mut, fs::path());  // the error names a file of the model directory
      // A rejection must name the file; an accepted value must still give a complete result.
      if (o.kind == Outcome::Accepted && !fs::exists(out / "sample_000.data")) o = {Outcome::PartialOutput, "exit 0 without the sample"};
      ++counts[o.kind];
      if (o.kind > Outcome::CleanError) {
        ++bad;
        std::fprintf(stderr, "%s = %s: %s %s\n", key.c_str(), value.c_str(), kind_name(o.kind), o.detail.c_str());
      }
    }
  }
  std::printf("| model.yaml keys | mutants | accepted | clean error | not one line | out of memory | hang | crash | partial output |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|\n");
  std::printf("| %zu | %zu", keys.size(), keys.size() * values.size());
  for (int k = Outcome::Accepted; k <= Outcome::PartialOutput; ++k) std::printf(" | %d", counts[static_cast<Outcome::Kind>(k)]);
  std::printf(" |\n\n%d mutated model.yaml files out of memory, hung, crashed, or failed without one line naming the file\n", bad);
  return bad ? 1 : 0;
}

}  // namespace

// haar_data import takes the exchange formats of hair datasets; .obj polylines are converted first.
bool runs_on(const std::string& tool, const std::string& ext) { return tool != "import" || ext != "obj"; }

// One tool's run on mutant `m`, and the output it must not leave behind when it fails.
struct Run {
  std::vector<std::string> argv;
  fs::path output;
};
Run tool_run(const std::string& name, const fs::path& bin, const fs::path& m, const fs::path& dir, const std::string& model) {
  const std::string data = (bin / "haar_data").string();
  if (name == "info") return {{data, "--threads", "1", "info", m.string()}, {}};
  if (name == "convert") return {{data, "--threads", "1", "convert", m.string(), (dir / "converted.obj").string()}, dir / "converted.obj"};
  if (name == "import")
    return {{data, "--threads", "1", "import", m.parent_path().string(), "-o", (dir / "imported.h5").string()}, dir / "imported.h5"};
  if (name == "render")
    return {{(bin / "haar_render").string(), "--threads", "1", m.string(), "--size", "96", "-o", (dir / "render.png").string()},
            dir / "render.png"};
  // The cheapest edit that still encodes the hair file: one inversion step, no fine-tuning, guide strands.
  return {{(bin / "haar_edit").string(), "--threads", "1", "--input", m.string(), "-p", "short hair", "--model", model, "--inversion-steps", "1",
           "--no-finetune", "--steps", "2", "--alphas", "0,1", "--strands", "0", "--formats", "data", "-o", (dir / "edit").string()},
          dir / "edit"};
}

int main(int argc, char** argv) {
  CLI::App app{"probe_mutants: mutated hair files through the tools that read them, under memory and time limits"};
  std::string bin = "build", out = "out/probe_mutants";
  int per_format = 500;
  double gib = 8, seconds = 20;
  std::uint64_t seed = 0;
  std::vector<std::string> formats{"data", "hair", "ply", "obj", "bin"}, tools{"info", "convert"};
  app.add_option("--bin", bin, "Folder of the haar tools (haar_data, haar_render, haar_edit)")->capture_default_str();
  app.add_option("-n,--mutants", per_format, "Mutants per format")->capture_default_str()->check(CLI::Range(1, 1000000));
  app.add_option("--formats", formats, "Formats (extensions)")->capture_default_str();
  app.add_option("--tools", tools, "Runs per mutant: info, convert, import (haar_data), render (haar_render), edit (haar_edit)")
      ->capture_default_str()
      ->check(CLI::IsMember({"info", "convert", "import", "render", "edit"}));
  app.add_option("--memory-gib", gib, "Address-space limit of each run, GiB")->capture_default_str()->check(CLI::Range(0.5, 1024.0));
  app.add_option("--timeout", seconds, "Wall-clock limit of each run, seconds")->capture_default_str()->check(CLI::Range(1.0, 3600.0));
  app.add_option("--seed", seed, "Mutation seed")->capture_default_str();
  app.add_option("-o,--out", out, "Work folder: seeds, failing mutants kept for reproduction")->capture_default_str();
  std::string haar_sample, model = "data/models/default";
  app.add_option("--haar-sample", haar_sample,
                 "Instead of hair files: set each numeric key of --model's model.yaml to large values and run this haar_sample");
  app.add_option("--model", model, "Model directory for --haar-sample and the edit runs")->capture_default_str();
  return run_app(app, argc, argv, [&] {
    const fs::path dir = fs::absolute(out), keep = dir / "failures";
    fs::remove_all(dir);
    fs::create_directories(keep);
    if (!haar_sample.empty()) return probe_model(fs::absolute(haar_sample).string(), model, dir, gib, std::max(seconds, 120.0));
    const std::string tool = (fs::absolute(bin) / "haar_data").string();
    // The seed: one procedural hairstyle of 300 strands, written in every format.
    const fs::path base = dir / "seed.data";
    if (std::system((tool + " --log-level error sample --strands 300 --seed 5 -o " + base.string()).c_str()) != 0)
      throw IoError(base.string() + ": haar_data sample failed");
    std::printf("| format | mutants | accepted | clean error | not one line | out of memory | hang | crash | partial output |\n");
    std::printf("|---|---|---|---|---|---|---|---|---|\n");
    int bad_total = 0;
    for (const auto& ext : formats) {
      const fs::path seed_file = dir / ("seed." + ext);
      if (ext != "data" && std::system((tool + " --log-level error convert " + base.string() + " " + seed_file.string()).c_str()) != 0)
        throw IoError(seed_file.string() + ": haar_data convert failed");
      const std::string original = io::load_file(seed_file);
      // Each tool once on the valid file, unlimited: it must accept it, and the caches a first run builds
      // (scalp maps, the head's SDF) are then not timed against the mutants.
      {
        const fs::path folder = dir / "import_in", m = folder / ("mutant." + ext);
        fs::remove_all(folder);
        fs::create_directories(folder);
        write_bytes(m, original);
        for (const auto& t : tools) {
          if (!runs_on(t, ext)) continue;
          const Run r = tool_run(t, fs::absolute(bin), m, dir, fs::absolute(model).string());
          fs::remove_all(r.output);
          const RunResult res = run_limited(r.argv, dir / "stderr.txt", gib, 3600);
          if (res.timed_out || !WIFEXITED(res.status) || WEXITSTATUS(res.status) != 0)
            throw IoError(seed_file.string() + ": " + t + " fails on the unmutated file: " + res.err.substr(0, 300));
        }
      }
      Rng rng = make_rng(seed, "probe/" + ext);
      std::map<Outcome::Kind, int> counts;
      const auto started = std::chrono::steady_clock::now();
      for (int i = 0; i < per_format; ++i) {
        std::string bytes = original;
        const std::string what = mutate(bytes, i % 5, rng);
        // Import reads a folder: the mutant is its only file. The output each run must not leave on failure.
        const fs::path folder = dir / "import_in", m = folder / ("mutant." + ext), err = dir / "stderr.txt";
        fs::remove_all(folder);
        fs::create_directories(folder);
        write_bytes(m, bytes);
        Outcome worst{Outcome::Accepted, ""};
        for (const auto& t : tools) {
          if (!runs_on(t, ext)) continue;
          const Run r = tool_run(t, fs::absolute(bin), m, dir, fs::absolute(model).string());
          fs::remove_all(r.output);
          const Outcome o = classify(run_limited(r.argv, err, gib, seconds), m, r.output);
          if (o.kind > worst.kind) worst = o;
        }
        ++counts[worst.kind];
        if (worst.kind > Outcome::CleanError) {
          ++bad_total;
          const fs::path kept = keep / (std::to_string(i) + "." + ext);
          fs::copy_file(m, kept, fs::copy_options::overwrite_existing);
          std::fprintf(stderr, "%s: %s (%s) %s\n", kept.c_str(), kind_name(worst.kind), what.c_str(), worst.detail.c_str());
        }
        if ((i + 1) % 100 == 0) {
          const double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
          std::fprintf(stderr, "  .%s %d/%d (%.0f s, ETA %.0f s)\n", ext.c_str(), i + 1, per_format, el, el / (i + 1) * (per_format - i - 1));
        }
      }
      std::printf("| .%s | %d", ext.c_str(), per_format);
      for (int k = Outcome::Accepted; k <= Outcome::PartialOutput; ++k) std::printf(" | %d", counts[static_cast<Outcome::Kind>(k)]);
      std::printf(" |\n");
      std::fflush(stdout);
    }
    std::printf("\n%d mutants out of memory, hung, crashed, or failed without one line naming the file (kept in %s)\n", bad_total,
                keep.c_str());
    return bad_total ? 1 : 0;
  });
}
