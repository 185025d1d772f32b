#include "haar/io/torch_checkpoint.h"

#include <algorithm>
#include <cstring>
#include <functional>
#include <numeric>

#include "haar/core/error.h"
#include "haar/io/io_util.h"
#include "haar/io/zip_archive.h"

namespace haar {
namespace {

// ---- values of the pickle machine -------------------------------------------------------------------

struct PyObj;
using Obj = std::shared_ptr<PyObj>;

struct Storage {
  std::string dtype;
  std::int64_t numel = 0;
  std::shared_ptr<const std::string> bytes;
};

struct PyObj {
  enum class Kind { None, Bool, Int, Float, Str, Bytes, List, Tuple, Dict, Global, Storage, Tensor } kind;
  std::int64_t i = 0;  // Bool, Int
  double f = 0;
  std::string s;  // Str, Bytes, Global ("module.name")
  std::vector<Obj> items;                   // List, Tuple
  std::vector<std::pair<Obj, Obj>> dict;    // Dict, in insertion order
  Storage storage;
  CheckpointTensor tensor;
};

Obj make(PyObj::Kind k) {
  auto o = std::make_shared<PyObj>();
  o->kind = k;
  return o;
}
Obj make_int(std::int64_t v, PyObj::Kind k = PyObj::Kind::Int) {
  Obj o = make(k);
  o->i = v;
  return o;
}
Obj make_str(std::string v, PyObj::Kind k = PyObj::Kind::Str) {
  Obj o = make(k);
  o->s = std::move(v);
  return o;
}

const char* kind_name(PyObj::Kind k) {
  switch (k) {
    case PyObj::Kind::None: return "None";
    case PyObj::Kind::Bool: return "bool";
    case PyObj::Kind::Int: return "int";
    case PyObj::Kind::Float: return "float";
    case PyObj::Kind::Str: return "str";
    case PyObj::Kind::Bytes: return "bytes";
    case PyObj::Kind::List: return "list";
    case PyObj::Kind::Tuple: return "tuple";
    case PyObj::Kind::Dict: return "dict";
    case PyObj::Kind::Global: return "global";
    case PyObj::Kind::Storage: return "storage";
    case PyObj::Kind::Tensor: return "tensor";
  }
  return "?";
}

constexpr std::int64_t kMaxTensorElements = std::int64_t{1} << 34;  // 64 GiB of float32
constexpr std::size_t kMaxVisits = 50'000'000;  // objects walked while flattening: bounds shared-subtree blow-up

struct DTypeInfo {
  const char* storage;  // torch.<storage> class
  const char* dtype;
  std::size_t size;
};
constexpr DTypeInfo kDTypes[] = {
    {"FloatStorage", "float32", 4}, {"DoubleStorage", "float64", 8}, {"HalfStorage", "float16", 2},
    {"BFloat16Storage", "bfloat16", 2}, {"LongStorage", "int64", 8}, {"IntStorage", "int32", 4},
    {"ShortStorage", "int16", 2},   {"CharStorage", "int8", 1},     {"ByteStorage", "uint8", 1},
    {"BoolStorage", "bool", 1}};

const DTypeInfo* dtype_by_storage(const std::string& cls) {
  for (const auto& d : kDTypes)
    if (cls == std::string("torch.") + d.storage) return &d;
  return nullptr;
}

// The callables a checkpoint may name. Anything else is refused before it could mean anything.
bool allowed_global(const std::string& g) {
  return g == "collections.OrderedDict" || g == "torch._utils._rebuild_tensor_v2" ||
         g == "torch._utils._rebuild_parameter" || g == "_codecs.encode" || dtype_by_storage(g) != nullptr;
}

// ---- the machine ------------------------------------------------------------------------------------

class Unpickler {
 public:
  Unpickler(std::string_view program, std::function<Storage(const std::string& key, const DTypeInfo&, std::int64_t)> load,
            const std::string& name)
      : p_(program), load_storage_(std::move(load)), name_(name) {}

  Obj run() {
    while (true) {
      const std::size_t at = pos_;
      const auto op = static_cast<unsigned char>(byte());
      switch (op) {
        case 0x80: byte(); break;                    // PROTO
        case 0x95: take(8); break;                   // FRAME (length hint)
        case '.': return pop(at);                    // STOP
        case 'N': push(make(PyObj::Kind::None)); break;
        case 0x88: push(make_int(1, PyObj::Kind::Bool)); break;
        case 0x89: push(make_int(0, PyObj::Kind::Bool)); break;
        case 'K': push(make_int(static_cast<unsigned char>(byte()))); break;
        case 'M': push(make_int(uint_le(2))); break;
        case 'J': push(make_int(static_cast<std::int32_t>(uint_le(4)))); break;
        case 0x8a: push(make_int(long1(at))); break;  // LONG1
        case 'G': push(binfloat()); break;
        case 'X': push(make_str(std::string(take(uint_le(4))))); break;
        case 0x8c: push(make_str(std::string(take(static_cast<unsigned char>(byte()))))); break;
        case 0x8d: push(make_str(std::string(take(uint_le(8))))); break;
        case 'U': push(make_str(std::string(take(static_cast<unsigned char>(byte()))))); break;
        case 'T': push(make_str(std::string(take(uint_le(4))))); break;
        case 'C': push(make_str(std::string(take(static_cast<unsigned char>(byte()))), PyObj::Kind::Bytes)); break;
        case 'B': push(make_str(std::string(take(uint_le(4))), PyObj::Kind::Bytes)); break;
        case 0x8e: push(make_str(std::string(take(uint_le(8))), PyObj::Kind::Bytes)); break;
        case '}': push(make(PyObj::Kind::Dict)); break;
        case ']': push(make(PyObj::Kind::List)); break;
        case ')': push(make(PyObj::Kind::Tuple)); break;
        case '(': marks_.push_back(stack_.size()); break;
        case 't': push(tuple_of(pop_mark(at))); break;
        case 0x85: push(tuple_of(pop_n(1, at))); break;
        case 0x86: push(tuple_of(pop_n(2, at))); break;
        case 0x87: push(tuple_of(pop_n(3, at))); break;
        case 'l': {
          Obj l = make(PyObj::Kind::List);
          l->items = pop_mark(at);
          push(l);
          break;
        }
        case 'd': {
          Obj d = make(PyObj::Kind::Dict);
          set_items(d, pop_mark(at), at);
          push(d);
          break;
        }
        case 'a': {
          Obj v = pop(at);
          expect(top(at), PyObj::Kind::List, at, "APPEND")->items.push_back(v);
          break;
        }
        case 'e': {
          std::vector<Obj> v = pop_mark(at);
          Obj l = expect(top(at), PyObj::Kind::List, at, "APPENDS");
          l->items.insert(l->items.end(), v.begin(), v.end());
          break;
        }
        case 's': {
          Obj v = pop(at), k = pop(at);
          set_items(top(at), {k, v}, at);
          break;
        }
        case 'u': {
          std::vector<Obj> kv = pop_mark(at);
          set_items(top(at), kv, at);
          break;
        }
        case 'q': memo_put(static_cast<unsigned char>(byte()), at); break;
        case 'r': memo_put(uint_le(4), at); break;
        case 0x94: memo_put(memo_.size(), at); break;  // MEMOIZE
        case 'h': push(memo_get(static_cast<unsigned char>(byte()), at)); break;
        case 'j': push(memo_get(uint_le(4), at)); break;
        case '0': pop(at); break;
        case 'c': {
          std::string module = line(), cls = line();
          push(global(module + "." + cls, at));
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          Obj cls = expect(pop(at), PyObj::Kind::Str, at, "STACK_GLOBAL"), module = expect(pop(at), PyObj::Kind::Str, at, "STACK_GLOBAL");
          push(global(module->s + "." + cls->s, at));
          break;
        }
        case 'R':
        case 0x81: {  // REDUCE, NEWOBJ
          Obj args = expect(pop(at), PyObj::Kind::Tuple, at, "REDUCE"), fn = expect(pop(at), PyObj::Kind::Global, at, "REDUCE");
          push(call(fn->s, args->items, at));
          break;
        }
        case 'b': {  // BUILD: only OrderedDict's `_metadata` and parameters' empty state arrive here
          pop(at);
          const Obj& target = top(at);
          if (target->kind != PyObj::Kind::Dict && target->kind != PyObj::Kind::Tensor)
            fail(at, std::string("BUILD on a ") + kind_name(target->kind) + " is not part of a checkpoint");
          break;
        }
        case 'Q': push(persistent(expect(pop(at), PyObj::Kind::Tuple, at, "BINPERSID")->items, at)); break;
        default: fail(at, "opcode 0x" + hex(op) + " is not accepted in a checkpoint");
      }
    }
  }

 private:
  [[noreturn]] void fail(std::size_t at, const std::string& what) const {
    throw IoError(name_ + ": data.pkl byte " + std::to_string(at) + ": " + what);
  }
  static std::string hex(unsigned v) {
    const char* d = "0123456789abcdef";
    return {d[(v >> 4) & 15], d[v & 15]};
  }

  char byte() { return take(1)[0]; }
  std::string_view take(std::uint64_t n) {
    if (n > p_.size() - pos_) fail(pos_, "truncated pickle (" + std::to_string(n) + " bytes wanted)");
    const std::string_view v = p_.substr(pos_, n);
    pos_ += n;
    return v;
  }
  std::uint64_t uint_le(int n) {
    const std::string_view b = take(static_cast<std::uint64_t>(n));
    std::uint64_t v = 0;
    for (int k = n - 1; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(b[static_cast<std::size_t>(k)]);
    return v;
  }
  std::int64_t long1(std::size_t at) {
    const auto n = static_cast<unsigned char>(byte());
    if (n > 8) fail(at, "integer wider than 64 bits");
    if (n == 0) return 0;
    std::uint64_t v = uint_le(n);
    if (n < 8 && (v >> (8 * n - 1)) & 1) v |= ~std::uint64_t{0} << (8 * n);  // sign-extend
    return static_cast<std::int64_t>(v);
  }
  Obj binfloat() {
    std::uint64_t bits = 0;
    for (char c : take(8)) bits = (bits << 8) | static_cast<unsigned char>(c);  // big-endian
    Obj o = make(PyObj::Kind::Float);
    std::memcpy(&o->f, &bits, 8);
    return o;
  }
  std::string line() {
    const std::size_t end = p_.find('\n', pos_);
    if (end == std::string_view::npos) fail(pos_, "unterminated GLOBAL name");
    std::string s(p_.substr(pos_, end - pos_));
    pos_ = end + 1;
    return s;
  }

  void push(Obj o) { stack_.push_back(std::move(o)); }
  Obj pop(std::size_t at) {
    if (stack_.empty() || (!marks_.empty() && stack_.size() <= marks_.back())) fail(at, "stack underflow");
    Obj o = std::move(stack_.back());
    stack_.pop_back();
    return o;
  }
  const Obj& top(std::size_t at) const {
    if (stack_.empty()) fail(at, "stack underflow");
    return stack_.back();
  }
  std::vector<Obj> pop_n(std::size_t n, std::size_t at) {
    std::vector<Obj> v(n);
    for (std::size_t k = n; k-- > 0;) v[k] = pop(at);
    return v;
  }
  std::vector<Obj> pop_mark(std::size_t at) {
    if (marks_.empty()) fail(at, "no MARK on the stack");
    const std::size_t m = marks_.back();
    marks_.pop_back();
    std::vector<Obj> v(stack_.begin() + static_cast<std::ptrdiff_t>(m), stack_.end());
    stack_.resize(m);
    return v;
  }
  static Obj tuple_of(std::vector<Obj> items) {
    Obj t = make(PyObj::Kind::Tuple);
    t->items = std::move(items);
    return t;
  }
  Obj expect(const Obj& o, PyObj::Kind k, std::size_t at, const char* op) const {
    if (o->kind != k)
      fail(at, std::string(op) + " expected a " + kind_name(k) + " but found a " + kind_name(o->kind));
    return o;
  }
  void set_items(const Obj& d, const std::vector<Obj>& kv, std::size_t at) {
    expect(d, PyObj::Kind::Dict, at, "SETITEMS");
    if (kv.size() % 2) fail(at, "odd number of items for a dict");
    for (std::size_t k = 0; k < kv.size(); k += 2) d->dict.emplace_back(kv[k], kv[k + 1]);
  }
  void memo_put(std::uint64_t key, std::size_t at) { memo_[key] = top(at); }
  Obj memo_get(std::uint64_t key, std::size_t at) const {
    const auto it = memo_.find(key);
    if (it == memo_.end()) fail(at, "memo key " + std::to_string(key) + " was never stored");
    return it->second;
  }

  Obj global(const std::string& g, std::size_t at) const {
    if (!allowed_global(g))
      fail(at, "global '" + g + "' is not allowed in a checkpoint (only tensors, storages and OrderedDict are)");
    return make_str(g, PyObj::Kind::Global);
  }

  static std::int64_t int_arg(const Obj& o, const char* what, std::size_t at, const Unpickler& u) {
    if (o->kind != PyObj::Kind::Int) u.fail(at, std::string(what) + " must be an int");
    return o->i;
  }
  std::vector<std::int64_t> int_tuple(const Obj& o, const char* what, std::size_t at) const {
    if (o->kind != PyObj::Kind::Tuple) fail(at, std::string(what) + " must be a tuple of ints");
    std::vector<std::int64_t> v;
    for (const Obj& x : o->items) v.push_back(int_arg(x, what, at, *this));
    return v;
  }

  Obj call(const std::string& fn, const std::vector<Obj>& args, std::size_t at) {
    if (fn == "collections.OrderedDict") {
      if (!args.empty()) fail(at, "OrderedDict with constructor arguments");
      return make(PyObj::Kind::Dict);
    }
    if (fn == "torch._utils._rebuild_tensor_v2") {
      if (args.size() < 4 || args[0]->kind != PyObj::Kind::Storage) fail(at, "malformed _rebuild_tensor_v2 call");
      return rebuild_tensor(args[0]->storage, int_arg(args[1], "storage offset", at, *this),
                            int_tuple(args[2], "tensor size", at), int_tuple(args[3], "tensor stride", at), at);
    }
    if (fn == "torch._utils._rebuild_parameter") {
      if (args.empty() || args[0]->kind != PyObj::Kind::Tensor) fail(at, "malformed _rebuild_parameter call");
      return args[0];
    }
    if (fn == "_codecs.encode") {  // how protocol 2 spells a bytes object: encode(text, 'latin1')
      if (args.size() != 2 || args[0]->kind != PyObj::Kind::Str) fail(at, "malformed _codecs.encode call");
      std::string out;
      for (std::size_t k = 0; k < args[0]->s.size(); ++k) {
        const auto c = static_cast<unsigned char>(args[0]->s[k]);
        if (c < 0x80) {
          out += static_cast<char>(c);
        } else if ((c & 0xe0) == 0xc0 && k + 1 < args[0]->s.size()) {  // UTF-8 of a latin-1 code point
          out += static_cast<char>(((c & 0x1f) << 6) | (static_cast<unsigned char>(args[0]->s[++k]) & 0x3f));
        } else {
          fail(at, "bytes outside latin-1 in _codecs.encode");
        }
      }
      return make_str(out, PyObj::Kind::Bytes);
    }
    fail(at, "'" + fn + "' cannot be called here");
  }

  Obj persistent(const std::vector<Obj>& pid, std::size_t at) {
    // ('storage', torch.FloatStorage, key, location, numel)
    if (pid.size() != 5 || pid[0]->kind != PyObj::Kind::Str || pid[0]->s != "storage" ||
        pid[1]->kind != PyObj::Kind::Global || pid[2]->kind != PyObj::Kind::Str)
      fail(at, "persistent id is not a ('storage', type, key, location, numel) record");
    const DTypeInfo* d = dtype_by_storage(pid[1]->s);
    if (!d) fail(at, "unknown storage type '" + pid[1]->s + "'");
    const std::int64_t numel = int_arg(pid[4], "storage size", at, *this);
    if (numel < 0) fail(at, "negative storage size");
    const std::string& key = pid[2]->s;
    if (auto it = storages_.find(key); it != storages_.end()) {
      Obj o = make(PyObj::Kind::Storage);
      o->storage = it->second;
      return o;
    }
    Obj o = make(PyObj::Kind::Storage);
    o->storage = load_storage_(key, *d, numel);
    storages_[key] = o->storage;
    return o;
  }

  Obj rebuild_tensor(const Storage& s, std::int64_t offset, std::vector<std::int64_t> size,
                     std::vector<std::int64_t> stride, std::size_t at) const {
    if (size.size() != stride.size()) fail(at, "tensor size and stride differ in rank");
    if (offset < 0) fail(at, "negative storage offset");
    // The furthest element must lie inside the storage; all arithmetic is checked against overflow.
    bool empty = false;
    std::int64_t last = offset;
    for (std::size_t k = 0; k < size.size(); ++k) {
      if (size[k] < 0 || stride[k] < 0) fail(at, "negative tensor size or stride");
      if (size[k] == 0) empty = true;
      std::int64_t span;
      if (size[k] > 0 && (__builtin_mul_overflow(size[k] - 1, stride[k], &span) || __builtin_add_overflow(last, span, &last)))
        fail(at, "tensor extent overflows");
    }
    if (!empty && last >= s.numel)
      fail(at, "tensor reaches element " + std::to_string(last) + " of a storage of " + std::to_string(s.numel));
    // Zero strides (expanded tensors) let a tiny storage claim any size; cap what a reader may allocate.
    std::int64_t numel = 1;
    for (std::int64_t d : size)
      if (__builtin_mul_overflow(numel, d, &numel) || numel > kMaxTensorElements)
        fail(at, "tensor of more than " + std::to_string(kMaxTensorElements) + " elements");
    Obj o = make(PyObj::Kind::Tensor);
    o->tensor.dtype = s.dtype;
    o->tensor.shape = std::move(size);
    o->tensor.stride = std::move(stride);
    o->tensor.offset = offset;
    o->tensor.storage = s.bytes;
    return o;
  }

  std::string_view p_;
  std::size_t pos_ = 0;
  std::function<Storage(const std::string&, const DTypeInfo&, std::int64_t)> load_storage_;
  const std::string& name_;
  std::vector<Obj> stack_;
  std::vector<std::size_t> marks_;
  std::map<std::uint64_t, Obj> memo_;
  std::map<std::string, Storage> storages_;
};

std::string scalar_text(const PyObj& o) {
  switch (o.kind) {
    case PyObj::Kind::Bool: return o.i ? "true" : "false";
    case PyObj::Kind::Int: return std::to_string(o.i);
    case PyObj::Kind::Float: {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%.17g", o.f);
      return buf;
    }
    default: return o.s;
  }
}

struct Flattener {
  Checkpoint& out;
  const std::string& name;
  std::vector<const PyObj*> path_objects;  // containers on the current path, to refuse cycles
  std::size_t visits = 0;

  void operator()(const Obj& o, const std::string& path) {
    constexpr std::size_t kMaxDepth = 64;
    if (++visits > kMaxVisits) throw IoError(name + ": more than " + std::to_string(kMaxVisits) + " objects");
    if (path_objects.size() > kMaxDepth)
      throw IoError(name + ": objects nested deeper than " + std::to_string(kMaxDepth) + " levels");
    const auto join = [&](const std::string& key) { return path.empty() ? key : path + "." + key; };
    const bool container =
        o->kind == PyObj::Kind::Dict || o->kind == PyObj::Kind::List || o->kind == PyObj::Kind::Tuple;
    if (container) {
      if (std::find(path_objects.begin(), path_objects.end(), o.get()) != path_objects.end())
        throw IoError(name + ": '" + path + "' contains itself");
      path_objects.push_back(o.get());
    }
    switch (o->kind) {
      case PyObj::Kind::Dict:
        for (const auto& [k, v] : o->dict) {
          if (k->kind != PyObj::Kind::Str && k->kind != PyObj::Kind::Int)
            throw IoError(name + ": dict key of type " + kind_name(k->kind) + " under '" + path + "'");
          (*this)(v, join(scalar_text(*k)));
        }
        break;
      case PyObj::Kind::List:
      case PyObj::Kind::Tuple:
        for (std::size_t k = 0; k < o->items.size(); ++k) (*this)(o->items[k], join(std::to_string(k)));
        break;
      case PyObj::Kind::Tensor: out.tensors[path] = o->tensor; break;
      case PyObj::Kind::Bool:
      case PyObj::Kind::Int:
      case PyObj::Kind::Float:
      case PyObj::Kind::Str: out.scalars[path] = scalar_text(*o); break;
      default: break;  // None, bytes, bare globals or storages carry nothing a model needs
    }
    if (container) path_objects.pop_back();
  }
};

}  // namespace

std::size_t CheckpointTensor::element_size() const {
  for (const auto& d : kDTypes)
    if (dtype == d.dtype) return d.size;
  return 0;
}

std::int64_t CheckpointTensor::numel() const {
  return std::accumulate(shape.begin(), shape.end(), std::int64_t{1}, std::multiplies<>());
}

void CheckpointTensor::copy_contiguous(void* out) const {
  const std::size_t es = element_size();
  const std::int64_t n = numel();
  if (n == 0) return;
  const char* base = storage->data() + static_cast<std::size_t>(offset) * es;
  auto* dst = static_cast<char*>(out);
  // Row-major strides of the shape; a tensor that already has them is one block.
  bool contiguous = true;
  for (std::int64_t k = static_cast<std::int64_t>(shape.size()) - 1, expect = 1; k >= 0; --k) {
    if (shape[static_cast<std::size_t>(k)] != 1 && stride[static_cast<std::size_t>(k)] != expect) contiguous = false;
    expect *= shape[static_cast<std::size_t>(k)];
  }
  if (contiguous) {
    std::memcpy(dst, base, static_cast<std::size_t>(n) * es);
    return;
  }
  std::vector<std::int64_t> index(shape.size(), 0);
  for (std::int64_t e = 0; e < n; ++e) {
    std::int64_t src = 0;
    for (std::size_t k = 0; k < shape.size(); ++k) src += index[k] * stride[k];
    std::memcpy(dst + static_cast<std::size_t>(e) * es, base + static_cast<std::size_t>(src) * es, es);
    for (std::size_t k = shape.size(); k-- > 0;) {
      if (++index[k] < shape[k]) break;
      index[k] = 0;
    }
  }
}

std::map<std::string, CheckpointTensor> Checkpoint::sub(const std::string& prefix) const {
  std::map<std::string, CheckpointTensor> out;
  const std::string p = prefix + ".";
  for (auto it = tensors.lower_bound(p); it != tensors.end() && it->first.compare(0, p.size(), p) == 0; ++it)
    out.emplace(it->first.substr(p.size()), it->second);
  return out;
}

Checkpoint read_torch_checkpoint_bytes(std::string bytes, const std::string& name) {
  const ZipArchive zip(std::move(bytes), name);
  // Every entry lives under one top-level folder (the archive name torch.save chose).
  std::string prefix;
  for (const auto& n : zip.names())
    if (n.size() >= 9 && n.compare(n.size() - 9, 9, "/data.pkl") == 0 && n.find('/') == n.size() - 9) prefix = n.substr(0, n.size() - 8);
  if (prefix.empty()) throw IoError(name + ": no <archive>/data.pkl entry; not a torch.save checkpoint");
  if (zip.has(prefix + "byteorder") && zip.entry(prefix + "byteorder") != "little")
    throw IoError(name + ": big-endian checkpoints are not supported");
  const auto load = [&](const std::string& key, const DTypeInfo& d, std::int64_t numel) {
    const std::string entry = prefix + "data/" + key;
    const std::string_view raw = zip.entry(entry);
    if (static_cast<std::uint64_t>(numel) > raw.size() / d.size)
      throw IoError(name + ": storage '" + entry + "' holds " + std::to_string(raw.size()) + " bytes, fewer than " +
                    std::to_string(numel) + " " + d.dtype + " elements");
    Storage s;
    s.dtype = d.dtype;
    s.numel = numel;
    s.bytes = std::make_shared<const std::string>(raw.substr(0, static_cast<std::size_t>(numel) * d.size));
    return s;
  };
  Unpickler machine(zip.entry(prefix + "data.pkl"), load, name);
  Checkpoint ckpt;
  Flattener{ckpt, name, {}, 0}(machine.run(), "");
  return ckpt;
}

Checkpoint read_torch_checkpoint(const std::filesystem::path& path) {
  return read_torch_checkpoint_bytes(io::load_file(path), path.string());
}

}  // namespace haar
