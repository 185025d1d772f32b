#include "haar/core/dtype.h"

#include "haar/core/error.h"

namespace haar {
namespace {

struct Entry {
  DType type;
  const char* name;
  std::size_t size;
};
constexpr Entry kTable[] = {
    {DType::F16, "F16", 2}, {DType::BF16, "BF16", 2}, {DType::F32, "F32", 4}, {DType::F64, "F64", 8},
    {DType::I8, "I8", 1},   {DType::U8, "U8", 1},     {DType::I16, "I16", 2}, {DType::U16, "U16", 2},
    {DType::I32, "I32", 4}, {DType::U32, "U32", 4},   {DType::I64, "I64", 8}, {DType::U64, "U64", 8},
    {DType::Bool, "BOOL", 1},
};

const Entry& entry(DType t) {
  for (const auto& e : kTable)
    if (e.type == t) return e;
  throw Error("unknown DType");
}

}  // namespace

std::size_t dtype_size(DType t) { return entry(t).size; }
std::string dtype_name(DType t) { return entry(t).name; }

DType dtype_from_name(const std::string& name) {
  for (const auto& e : kTable)
    if (name == e.name) return e.type;
  throw IoError("unknown dtype '" + name + "'");
}

}  // namespace haar
