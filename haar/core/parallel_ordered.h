#pragma once
// An ordered parallel map for work whose results must be written in index order (datasets, sheets):
// produce(i) runs on `threads` threads in blocks, consume(i, result) on the calling thread in index order,
// so the bytes written do not depend on the thread count. The first exception of a block is rethrown
// after the block has joined.
#include <algorithm>
#include <cstddef>
#include <exception>
#include <thread>
#include <vector>

#include "haar/core/runtime.h"

namespace haar {

// `requested` threads, or all cores for 0.
inline int worker_threads(int requested) { return requested > 0 ? requested : hardware_threads(); }

template <class T, class Produce, class Consume>
void parallel_ordered(std::size_t n, int threads, Produce produce, Consume consume) {
  const std::size_t block = static_cast<std::size_t>(std::max(1, threads));
  std::vector<T> results(block);
  for (std::size_t start = 0; start < n; start += block) {
    const std::size_t count = std::min(block, n - start);
    std::vector<std::exception_ptr> errors(count);
    std::vector<std::thread> pool;
    for (std::size_t k = 0; k < count; ++k)
      pool.emplace_back([&, k] {
        try {
          results[k] = produce(start + k);
        } catch (...) {
          errors[k] = std::current_exception();
        }
      });
    for (auto& t : pool) t.join();
    for (std::size_t k = 0; k < count; ++k) {
      if (errors[k]) std::rethrow_exception(errors[k]);
      consume(start + k, std::move(results[k]));
    }
  }
}

}  // namespace haar
