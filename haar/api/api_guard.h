#pragma once
// The public API's promise (haar/haar.h): every failure reaches the caller as a haar::Error. Library code
// throws its own subclasses already; this turns what escapes from below (LibTorch's c10::Error,
// std::filesystem_error, std::bad_alloc, …) into one, with the message kept.
#include <exception>
#include <new>
#include <utility>

#include "haar/core/error.h"

namespace haar {

template <class F>
decltype(auto) api_guard(F&& f) {
  try {
    return std::forward<F>(f)();
  } catch (const Error&) {
    throw;
  } catch (const std::bad_alloc&) {
    throw Error("out of memory; sample fewer or smaller hairstyles (n, strands)");
  } catch (const std::exception& e) {
    throw Error(e.what());
  }
}

}  // namespace haar
