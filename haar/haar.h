#pragma once
// haar's public C++ API: load a model, sample hairstyles from prompts or condition files, write them
// in DCC formats and render previews (docs/cpp_library.md). With find_package(haar CONFIG) and the
// target haar::haar; it needs no LibTorch headers. Errors are haar::Error (a std::runtime_error).
#include "haar/api/generator.h"
#include "haar/api/hairstyle.h"
#include "haar/api/library_info.h"
#include "haar/core/error.h"
#include "haar/core/export.h"

