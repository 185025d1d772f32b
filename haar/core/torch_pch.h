#pragma once
// Precompiled for every haar translation unit that includes LibTorch (see CMakeLists.txt).
#include <torch/torch.h>
