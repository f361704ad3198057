#include "io/npy.hpp"

#include <algorithm>
#include <cstring>
#include <numeric>
#include <regex>
#include <span>
#include <sstream>
#include <string>

#include "core/error.hpp"
#include "core/finite.hpp"
#include "io/atomic_file.hpp"
#include "io/mmap_file.hpp"

namespace casg::io {

static int64_t element_count(const std::vector<int64_t>& shape) {
  return std::accumulate(shape.begin(), shape.end(), int64_t{1}, std::multiplies<>());
}

std::string npy_bytes(const std::vector<int64_t>& shape, const std::string& descr,
                      size_t item_bytes, std::string_view data) {
  check(data.size() == size_t(element_count(shape)) * item_bytes,
        "npy_bytes: data does not fill the shape");
  std::string dims;
  for (int64_t d : shape) dims += std::to_string(d) + ",";
  if (shape.size() > 1) dims.pop_back();
  std::string header =
      "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  // Magic (6) + version (2) + length (2) + header + '\n' is padded to a multiple of 64.
  size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  std::string bytes = "\x93NUMPY";
  bytes.push_back(1);
  bytes.push_back(0);
  uint16_t len = static_cast<uint16_t>(header.size());
  bytes.append(reinterpret_cast<const char*>(&len), 2);
  bytes += header;
  bytes.append(data);
  return bytes;
}

void write_npy(const std::filesystem::path& path, const std::vector<int64_t>& shape,
               const float* data) {
  const size_t n = size_t(element_count(shape));
  check_finite_rows(std::span<const float>(data, n), shape.empty() ? 1 : size_t(shape.back()),
                    path.string(), "row", "column");
  write_file_atomic(path, npy_bytes(shape, "<f4", 4,
                                    std::string_view(reinterpret_cast<const char*>(data), n * 4)));
}

NpyArray read_npy(const std::filesystem::path& path) {
  return parse_npy(read_file(path), path.string());
}

namespace {

template <class T>
float load_as_float(const char* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return static_cast<float>(v);
}

// One element of a supported dtype at p, as a float.
float element(const char* p, char kind, size_t item) {
  switch (kind) {
    case 'f':
      return item == 4 ? load_as_float<float>(p) : load_as_float<double>(p);
    case 'i':
      return item == 4 ? load_as_float<int32_t>(p) : load_as_float<int64_t>(p);
    default:
      return item == 4 ? load_as_float<uint32_t>(p) : load_as_float<uint64_t>(p);
  }
}

}  // namespace

NpyHeader parse_npy_header(std::string_view bytes, const std::string& name) {
  check(bytes.size() >= 10 && bytes.compare(0, 6, "\x93NUMPY") == 0, name + ": not a .npy file");
  const int major = static_cast<unsigned char>(bytes[6]);
  size_t header_len = 0, header_start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) | static_cast<unsigned char>(bytes[9]) << 8;
    header_start = 10;
  } else {
    check(bytes.size() >= 12, name + ": truncated .npy header");
    uint32_t l;
    std::memcpy(&l, bytes.data() + 8, 4);
    header_len = l;
    header_start = 12;
  }
  check(bytes.size() >= header_start + header_len, name + ": truncated .npy header");
  const std::string header(bytes.substr(header_start, header_len));
  NpyHeader h;
  std::smatch m;
  check(std::regex_search(header, m, std::regex("'descr':\\s*'([<|=])([fiu])([48])'")),
        name + ": only little-endian float32/float64 or 32/64-bit integer .npy is supported");
  h.kind = m[2].str()[0];
  h.item = m[3].str()[0] == '8' ? 8 : 4;
  const size_t item = h.item;
  check(header.find("'fortran_order': False") != std::string::npos,
        name + ": Fortran-order arrays are not supported");
  check(std::regex_search(header, m, std::regex("'shape':\\s*\\(([^)]*)\\)")),
        name + ": .npy header has no shape");
  const size_t data_start = header_start + header_len;
  // Each dimension a plain non-negative integer ("(5,)" and "()" included), and their product
  // checked against the bytes present as it is formed, so no shape can overflow or over-allocate.
  const std::string dims = m[1].str(),
                    bad_shape = name + ": bad shape (" + dims + ") in the .npy header";
  const size_t capacity = (bytes.size() - data_start) / item;
  size_t count = 1;
  std::istringstream fields(dims);
  for (std::string f; std::getline(fields, f, ',');) {
    f.erase(0, f.find_first_not_of(" \t"));
    f.erase(f.find_last_not_of(" \t") + 1);
    if (f.empty() && fields.eof()) break;  // the trailing comma of a 1-D shape
    check(!f.empty() && f.size() <= 19 && f.find_first_not_of("0123456789") == std::string::npos,
          bad_shape);  // 19 digits fit an unsigned 64-bit
    h.shape.push_back(int64_t(std::stoull(f)));
    check(h.shape.back() >= 0, bad_shape);  // above 2^63
  }
  const std::string too_short = name + ": data shorter than its shape (" + dims + ")";
  // A zero anywhere makes the array empty, (7, 0) included; otherwise the product is checked
  // against the data as it is formed.
  if (std::find(h.shape.begin(), h.shape.end(), 0) != h.shape.end()) count = 0;
  for (size_t i = 0; i < h.shape.size() && count > 0; ++i) {
    const size_t d = size_t(h.shape[i]);
    check(count <= capacity / d, too_short);
    count *= d;
  }
  check(count <= capacity, too_short);
  h.data_offset = data_start;
  h.count = count;
  return h;
}

NpyArray parse_npy(std::string_view bytes, const std::string& name) {
  const NpyHeader h = parse_npy_header(bytes, name);
  const char kind = h.kind;
  const size_t item = h.item, count = h.count, data_start = h.data_offset;
  NpyArray arr;
  arr.shape = h.shape;
  arr.data.resize(count);
  if (kind == 'f' && item == 4) {
    if (count > 0)  // an empty vector's data() may be null, which memcpy must not get
      std::memcpy(arr.data.data(), bytes.data() + data_start, count * 4);
  } else {
    for (size_t i = 0; i < count; ++i)
      arr.data[i] = element(bytes.data() + data_start + item * i, kind, item);
  }
  return arr;
}

MappedNpy::MappedNpy(const std::filesystem::path& path)
    : file_(std::make_unique<MappedFile>(path)) {
  const std::string_view bytes(reinterpret_cast<const char*>(file_->data()), file_->size());
  const NpyHeader h = parse_npy_header(bytes, path.string());
  check(h.kind == 'f' && h.item == 4, path.string() + ": not float32 (a cache file casg wrote is)");
  shape_ = h.shape;
  count_ = h.count;
  // The header pads the data to a multiple of 64 bytes (write_npy; numpy too), so it is aligned.
  data_ = reinterpret_cast<const float*>(file_->data() + h.data_offset);
  check(h.data_offset % alignof(float) == 0, path.string() + ": data not aligned for float32");
}

MappedNpy::~MappedNpy() = default;

void MappedNpy::release() const { file_->release(); }

}  // namespace casg::io
