#include "io/torch_checkpoint.hpp"

#include <algorithm>
#include <cstring>
#include <functional>
#include <unordered_map>

#include "core/error.hpp"

namespace casg::io {
namespace {

// ---- zip (stored entries only; zip64 aware) -------------------------------------------------

struct ZipEntry {
  const uint8_t* data;
  uint64_t size;
};

class Reader {
 public:
  Reader(const uint8_t* base, uint64_t size, std::string what) : p_(base), n_(size), what_(what) {}
  template <typename T>
  T at(uint64_t off) const {
    check(off + sizeof(T) <= n_ && off + sizeof(T) >= off, what_ + ": truncated (read past end)");
    T v;
    std::memcpy(&v, p_ + off, sizeof(T));
    return v;
  }
  // The T at `off`, and `off` moved past it: a pickle's operands, read in order.
  template <typename T>
  T next(uint64_t& off) const {
    const T v = at<T>(off);
    off += sizeof(T);
    return v;
  }
  const uint8_t* ptr(uint64_t off, uint64_t len) const {
    check(off <= n_ && len <= n_ - off, what_ + ": truncated (read past end)");
    return p_ + off;
  }
  uint64_t size() const { return n_; }

 private:
  const uint8_t* p_;
  uint64_t n_;
  std::string what_;
};

std::unordered_map<std::string, ZipEntry> read_zip(const MappedFile& file) {
  const std::string& fn = file.name();
  const Reader r(file.data(), file.size(), fn);
  // End of central directory: 22 bytes plus a comment of up to 64 KiB at the very end.
  int64_t eocd = -1;
  for (int64_t off = int64_t(file.size()) - 22;
       off >= 0 && off >= int64_t(file.size()) - 22 - 65535; --off)
    if (r.at<uint32_t>(uint64_t(off)) == 0x06054b50) {
      eocd = off;
      break;
    }
  check(eocd >= 0,
        fn + ": not a complete zip archive (no end-of-central-directory record; truncated?)");
  uint64_t count = r.at<uint16_t>(eocd + 10), cd_size = r.at<uint32_t>(eocd + 12),
           cd_off = r.at<uint32_t>(eocd + 16);
  if (count == 0xffff || cd_size == 0xffffffffu || cd_off == 0xffffffffu) {
    check(eocd >= 20 && r.at<uint32_t>(eocd - 20) == 0x07064b50, fn + ": bad zip64 locator");
    const uint64_t z = r.at<uint64_t>(eocd - 20 + 8);
    check(r.at<uint32_t>(z) == 0x06064b50, fn + ": bad zip64 end-of-central-directory record");
    count = r.at<uint64_t>(z + 32);
    cd_size = r.at<uint64_t>(z + 40);
    cd_off = r.at<uint64_t>(z + 48);
  }
  check(cd_off + cd_size <= file.size(), fn + ": zip central directory out of range (truncated?)");
  std::unordered_map<std::string, ZipEntry> entries;
  uint64_t p = cd_off;
  for (uint64_t i = 0; i < count; ++i) {
    check(r.at<uint32_t>(p) == 0x02014b50, fn + ": corrupt zip central directory");
    const uint16_t method = r.at<uint16_t>(p + 10);
    uint64_t csize = r.at<uint32_t>(p + 20), usize = r.at<uint32_t>(p + 24);
    const uint16_t name_len = r.at<uint16_t>(p + 28), extra_len = r.at<uint16_t>(p + 30),
                   comment_len = r.at<uint16_t>(p + 32);
    uint64_t local = r.at<uint32_t>(p + 42);
    const std::string name(reinterpret_cast<const char*>(r.ptr(p + 46, name_len)), name_len);
    // zip64 extra field: the 64-bit values follow in this order, present only when saturated.
    for (uint64_t e = p + 46 + name_len; e + 4 <= p + 46 + name_len + extra_len;) {
      const uint16_t id = r.at<uint16_t>(e), len = r.at<uint16_t>(e + 2);
      if (id == 0x0001) {
        uint64_t q = e + 4;
        if (usize == 0xffffffffu) usize = r.at<uint64_t>(q), q += 8;
        if (csize == 0xffffffffu) csize = r.at<uint64_t>(q), q += 8;
        if (local == 0xffffffffu) local = r.at<uint64_t>(q);
      }
      e += 4 + len;
    }
    check(r.at<uint32_t>(local) == 0x04034b50,
          fn + ": corrupt zip local header for '" + name + "'");
    const uint64_t data = local + 30 + r.at<uint16_t>(local + 26) + r.at<uint16_t>(local + 28);
    check(data <= file.size() && csize <= file.size() - data,
          fn + ": zip entry '" + name + "' extends past the end of the file (truncated?)");
    if (method != 0)
      check(name.find("/data/") == std::string::npos && name.find("data.pkl") == std::string::npos,
            fn + ": zip entry '" + name +
                "' is compressed; PyTorch checkpoints store entries "
                "uncompressed (re-save with torch.save)");
    if (method == 0) entries[name] = ZipEntry{file.data() + data, usize};
    p += 46 + name_len + extra_len + comment_len;
  }
  return entries;
}

// ---- pickle (the subset torch.save emits for state dicts) -----------------------------------

struct Value;
using V = std::shared_ptr<Value>;
struct Value {
  enum Kind { None, Bool, Int, Float, String, Tuple, List, Dict, Global, Storage, Tensor, Object };
  Kind kind = None;
  int64_t i = 0;
  double f = 0;
  std::string s;             // String text, Global/Object "module.name", Storage key
  std::vector<V> items;      // Tuple/List elements; Dict as key, value, key, value ...
  DType dtype = DType::F32;  // Storage, Tensor
  V storage;                 // Tensor
  int64_t offset = 0;
  std::vector<int64_t> shape, strides;
  int depth = 0;  // containers below this one: bounded, so no walk or destructor recurses deeply
};

// A state dict is a few levels deep; a hostile pickle nests 10^6 levels or holds itself.
constexpr int kMaxPickleDepth = 100;

V make(Value::Kind k) {
  auto v = std::make_shared<Value>();
  v->kind = k;
  return v;
}

DType storage_dtype(const std::string& type, const std::string& where) {
  static const std::pair<const char*, DType> table[] = {
      {"torch.DoubleStorage", DType::F64}, {"torch.FloatStorage", DType::F32},
      {"torch.HalfStorage", DType::F16},   {"torch.BFloat16Storage", DType::BF16},
      {"torch.LongStorage", DType::I64},   {"torch.IntStorage", DType::I32},
      {"torch.ShortStorage", DType::I16},  {"torch.CharStorage", DType::I8},
      {"torch.ByteStorage", DType::U8},    {"torch.BoolStorage", DType::Bool},
      {"torch.float64", DType::F64},       {"torch.float32", DType::F32},
      {"torch.float16", DType::F16},       {"torch.bfloat16", DType::BF16},
      {"torch.int64", DType::I64},         {"torch.int32", DType::I32},
      {"torch.int16", DType::I16},         {"torch.int8", DType::I8},
      {"torch.uint8", DType::U8},          {"torch.bool", DType::Bool}};
  for (const auto& [name, t] : table)
    if (type == name) return t;
  fail(where + ": unsupported storage type '" + type + "'");
}

std::vector<int64_t> int_tuple(const V& v, const std::string& where) {
  check(v && (v->kind == Value::Tuple || v->kind == Value::List), where + ": expected a tuple");
  std::vector<int64_t> out;
  for (const auto& e : v->items) {
    check(e->kind == Value::Int, where + ": expected integers");
    out.push_back(e->i);
  }
  return out;
}

V call(const V& callable, const V& args, const std::string& where) {
  const std::string& fn = callable->s;
  const auto arg = [&](size_t k) {
    check(args->items.size() > k, where + ": too few arguments to " + fn);
    return args->items[k];
  };
  if (fn == "collections.OrderedDict" || fn == "builtins.dict") return make(Value::Dict);
  if (fn == "torch._utils._rebuild_tensor_v2" || fn == "torch._utils._rebuild_tensor" ||
      fn == "torch._utils._rebuild_tensor_v3") {
    V t = make(Value::Tensor);
    t->storage = arg(0);
    check(t->storage->kind == Value::Storage, where + ": tensor without a storage");
    check(arg(1)->kind == Value::Int, where + ": bad storage offset");
    t->offset = arg(1)->i;
    t->shape = int_tuple(arg(2), where);
    t->strides = int_tuple(arg(3), where);
    t->dtype = t->storage->dtype;
    if (fn == "torch._utils._rebuild_tensor_v3" && arg(6)->kind == Value::Global)
      t->dtype = storage_dtype(arg(6)->s, where);
    return t;
  }
  if (fn == "torch._utils._rebuild_parameter" || fn == "torch._utils._rebuild_parameter_with_state")
    return arg(0);
  V o = make(Value::Object);  // anything else is kept opaque and skipped if it's not a tensor
  o->s = fn;
  return o;
}

V unpickle(const uint8_t* data, uint64_t size, const std::string& where) {
  const Reader r(data, size, where);
  std::vector<V> stack;
  std::vector<size_t> marks;
  std::unordered_map<uint64_t, V> memo;
  uint64_t p = 0;
  const auto pop = [&] {
    check(!stack.empty(), where + ": pickle stack underflow");
    V v = stack.back();
    stack.pop_back();
    return v;
  };
  const auto pop_mark = [&] {
    check(!marks.empty() && marks.back() <= stack.size(), where + ": pickle MARK missing");
    std::vector<V> items(stack.begin() + long(marks.back()), stack.end());
    stack.resize(marks.back());
    marks.pop_back();
    return items;
  };
  const auto str = [&](uint64_t len) {
    const char* c = reinterpret_cast<const char*>(r.ptr(p, len));
    p += len;
    V v = make(Value::String);
    v->s.assign(c, len);
    return v;
  };
  const auto line = [&] {
    std::string s;
    for (char c; (c = char(r.at<uint8_t>(p++))) != '\n';) s += c;
    return s;
  };
  const auto top = [&]() -> V& {
    check(!stack.empty(), where + ": pickle stack underflow");
    return stack.back();
  };
  // Every element enters a container here: depth counted, a container never inside itself.
  const auto adopt = [&](const V& c, const std::vector<V>& items) {
    for (const V& e : items) {
      check(e.get() != c.get(), where + ": a pickled container that holds itself");
      c->depth = std::max(c->depth, e->depth + 1);
      check(c->depth <= kMaxPickleDepth, where + ": pickle nested more than " +
                                             std::to_string(kMaxPickleDepth) + " levels deep");
      c->items.push_back(e);
    }
  };
  const auto push_int = [&](int64_t i) {
    V v = make(Value::Int);
    v->i = i;
    stack.push_back(v);
  };
  const auto dict_set = [&](V& d, std::vector<V>& kv) {
    if (d->kind != Value::Dict) return;  // e.g. SETITEMS on an opaque object: ignore
    adopt(d, kv);
  };
  for (;;) {
    const uint64_t at = p;
    const uint8_t op = r.at<uint8_t>(p++);
    switch (op) {
      case 0x80:
        p += 1;
        break;  // PROTO
      case 0x95:
        p += 8;
        break;  // FRAME
      case '.':
        check(stack.size() == 1, where + ": pickle ended with a bad stack");
        return stack[0];
      case '(':
        marks.push_back(stack.size());
        break;
      case '}':
        stack.push_back(make(Value::Dict));
        break;
      case ']':
        stack.push_back(make(Value::List));
        break;
      case ')':
        stack.push_back(make(Value::Tuple));
        break;
      case 'N':
        stack.push_back(make(Value::None));
        break;
      case 0x88:
      case 0x89: {
        V v = make(Value::Bool);
        v->i = op == 0x88;
        stack.push_back(v);
        break;
      }
      case 'K':
        push_int(r.next<uint8_t>(p));
        break;
      case 'M':
        push_int(r.next<uint16_t>(p));
        break;
      case 'J':
        push_int(r.next<int32_t>(p));
        break;
      case 0x8a: {  // LONG1: little-endian two's complement
        const uint8_t n = r.at<uint8_t>(p++);
        check(n <= 8, where + ": integer too large at byte " + std::to_string(at));
        int64_t v = 0;
        for (uint8_t k = 0; k < n; ++k) v |= int64_t(r.at<uint8_t>(p + k)) << (8 * k);
        if (n > 0 && n < 8 && (r.at<uint8_t>(p + n - 1) & 0x80)) v -= int64_t(1) << (8 * n);
        p += n;
        push_int(v);
        break;
      }
      case 'G': {  // BINFLOAT, big-endian
        uint64_t bits = 0;
        for (int k = 0; k < 8; ++k) bits = bits << 8 | r.at<uint8_t>(p + k);
        p += 8;
        V v = make(Value::Float);
        std::memcpy(&v->f, &bits, 8);
        stack.push_back(v);
        break;
      }
      // Strings and bytes, by the width of their length: SHORT_BINUNICODE, SHORT_BINSTRING,
      // SHORT_BINBYTES; BINUNICODE, BINSTRING, BINBYTES; BINUNICODE8, BINBYTES8.
      case 0x8c:
      case 'U':
      case 'C':
        stack.push_back(str(r.next<uint8_t>(p)));
        break;
      case 'X':
      case 'T':
      case 'B':
        stack.push_back(str(r.next<uint32_t>(p)));
        break;
      case 0x8d:
      case 0x8e:
        stack.push_back(str(r.next<uint64_t>(p)));
        break;
      case 'q':
        memo[r.next<uint8_t>(p)] = top();
        break;
      case 'r':
        memo[r.next<uint32_t>(p)] = top();
        break;
      case 0x94:
        memo[memo.size()] = top();
        break;  // MEMOIZE
      case 'h':
      case 'j': {
        const uint64_t k = op == 'h' ? r.next<uint8_t>(p) : r.next<uint32_t>(p);
        const auto it = memo.find(k);
        check(it != memo.end(), where + ": pickle memo key " + std::to_string(k) + " missing");
        stack.push_back(it->second);
        break;
      }
      case 'c': {  // GLOBAL "module\nname\n"
        V g = make(Value::Global);
        const std::string module = line();
        g->s = module + "." + line();
        stack.push_back(g);
        break;
      }
      case 0x93: {  // STACK_GLOBAL
        V name = pop(), module = pop();
        V g = make(Value::Global);
        g->s = module->s + "." + name->s;
        stack.push_back(g);
        break;
      }
      case 0x85:
      case 0x86:
      case 0x87: {
        const size_t n = op - 0x84u;
        check(stack.size() >= n, where + ": pickle stack underflow");
        V t = make(Value::Tuple);
        adopt(t, std::vector<V>(stack.end() - long(n), stack.end()));
        stack.resize(stack.size() - n);
        stack.push_back(t);
        break;
      }
      case 't':  // TUPLE, LIST, DICT: the items since the mark
      case 'l':
      case 'd': {
        V t = make(op == 't' ? Value::Tuple : op == 'l' ? Value::List : Value::Dict);
        adopt(t, pop_mark());
        stack.push_back(t);
        break;
      }
      case 'a': {
        V v = pop();
        adopt(top(), {v});
        break;
      }
      case 'e': {
        adopt(top(), pop_mark());
        break;
      }
      case 's': {
        V val = pop(), key = pop();
        std::vector<V> kv{key, val};
        dict_set(top(), kv);
        break;
      }
      case 'u': {
        auto kv = pop_mark();
        check(kv.size() % 2 == 0, where + ": odd SETITEMS");
        dict_set(top(), kv);
        break;
      }
      case 'R': {
        V args = pop(), fn = pop();
        check(fn->kind == Value::Global,
              where + ": REDUCE on a non-global at byte " + std::to_string(at));
        stack.push_back(call(fn, args, where));
        break;
      }
      case 0x81: {  // NEWOBJ
        V args = pop(), cls = pop();
        V o = cls->kind == Value::Global ? call(cls, args, where) : make(Value::Object);
        stack.push_back(o);
        break;
      }
      case 'b':
        pop();
        break;     // BUILD: state (e.g. a state dict's _metadata) is not needed
      case 'Q': {  // BINPERSID: ('storage', storage_type, key, location, numel)
        V pid = pop();
        check(pid->kind == Value::Tuple && pid->items.size() >= 5 && pid->items[0]->s == "storage",
              where + ": unknown persistent id");
        V s = make(Value::Storage);
        s->dtype = storage_dtype(pid->items[1]->s, where);
        s->s = pid->items[2]->s;
        s->i = pid->items[4]->i;
        stack.push_back(s);
        break;
      }
      case '0':
        pop();
        break;
      case '2':
        stack.push_back(top());
        break;
      default: {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02x", op);
        fail(where + ": unsupported pickle opcode " + hex + " at byte " + std::to_string(at));
      }
    }
  }
}

}  // namespace

TensorMap parse_torch_checkpoint(const MappedFile& file) {
  const std::string& fn = file.name();
  const auto entries = read_zip(file);
  std::string prefix;
  const ZipEntry* pkl = nullptr;
  for (const auto& [name, e] : entries) {
    if (name.size() >= 8 && name.compare(name.size() - 8, 8, "data.pkl") == 0 &&
        name.find('/') == name.size() - 9) {
      prefix = name.substr(0, name.size() - 8);
      pkl = &e;
    }
  }
  check(pkl != nullptr, fn + ": zip archive without <archive>/data.pkl (not a PyTorch checkpoint)");
  if (const auto bo = entries.find(prefix + "byteorder"); bo != entries.end())
    check(std::string(reinterpret_cast<const char*>(bo->second.data), bo->second.size) != "big",
          fn + ": big-endian checkpoint not supported");
  const V root = unpickle(pkl->data, pkl->size, fn + ": " + prefix + "data.pkl");

  TensorMap out;
  std::function<void(const V&, const std::string&, int)> walk =
      [&](const V& d, const std::string& pre, int depth) {
        // Containers are depth-bounded as built, but memo references can still close a cycle.
        check(depth <= kMaxPickleDepth, fn + ": state dict nested more than " +
                                            std::to_string(kMaxPickleDepth) +
                                            " levels deep (or holding itself)");
        for (size_t k = 0; k + 1 < d->items.size(); k += 2) {
          const V& key = d->items[k];
          const V& val = d->items[k + 1];
          if (key->kind != Value::String) continue;
          const std::string name = pre + key->s;
          if (val->kind == Value::Dict) {
            walk(val, name + ".", depth + 1);
            continue;
          }
          if (val->kind != Value::Tensor) continue;
          const std::string where = fn + ": tensor '" + name + "'";
          const auto it = entries.find(prefix + "data/" + val->storage->s);
          check(it != entries.end(),
                where + ": storage '" + val->storage->s + "' missing from archive");
          const size_t es = dtype_size(val->dtype);
          const int64_t storage_numel = int64_t(it->second.size / es);
          check(val->shape.size() == val->strides.size(), where + ": size and stride ranks differ");
          TensorView t;
          t.dtype = val->dtype;
          t.shape = val->shape;
          t.strides = val->strides;
          int64_t last = val->offset;  // highest element index the view touches
          bool empty = false, overflow = false;
          for (size_t i = 0; i < t.shape.size(); ++i) {
            check(t.shape[i] >= 0 && t.strides[i] >= 0, where + ": negative size or stride");
            int64_t reach = 0;
            if (t.shape[i] == 0)
              empty = true;
            else
              overflow |= __builtin_mul_overflow(t.shape[i] - 1, t.strides[i], &reach) ||
                          __builtin_add_overflow(last, reach, &last);
          }
          check(!overflow,
                where + ": view (shape " + shape_string(t.shape) + ") overflows 64-bit offsets");
          check(val->offset >= 0 && (empty || last < storage_numel),
                where + ": view (offset " + std::to_string(val->offset) + ", shape " +
                    shape_string(t.shape) + ") out of range of its storage (" +
                    std::to_string(storage_numel) + " elements)");
          t.data = it->second.data + val->offset * int64_t(es);
          out.emplace(name, std::move(t));
        }
      };
  check(root->kind == Value::Dict, fn + ": checkpoint is not a dict of tensors");
  walk(root, "", 0);
  return out;
}

}  // namespace casg::io
