#pragma once
// Work that may crash inside a C library, tried first in a forked child process. libhdf5 1.10.8 has
// a use-after-free in H5Aexists that a corrupted file reaches (fuzz/findings/hdf5/, docs/robustness.md):
// run in a child, such a file costs the child and becomes an error message in the tool.
#include <functional>
#include <optional>
#include <string>

namespace haar {

// Runs `probe` in a child process (fork; the child runs nothing else and ends with _exit). Returns nullopt
// when the child finished, whatever `probe` threw (the caller repeats the work and reports its own
// errors), else how it ended: "crashed with signal 11 (Segmentation fault)", "ended with exit code 3".
// Inconclusive cases give nullopt too, and the caller just goes on: no child could be started, the child
// did not finish within `timeout_s` (it is killed, with a warning: a lock held by another thread at the
// fork is likelier than a library looping), or a fuzzing build (HAAR_FUZZING), whose crashes are findings.
std::optional<std::string> crash_in_child(const std::function<void()>& probe, double timeout_s);

}  // namespace haar
