#include "io/npz.hpp"

#include <zip.h>

#include <cstring>

#include "core/error.hpp"
#include "core/finite.hpp"
#include "io/atomic_file.hpp"

namespace casg::io {

struct NpzFile::Archive {
  zip_t* zip = nullptr;
  ~Archive() {
    if (zip) zip_discard(zip);  // opened read-only: nothing to write back
  }
};

NpzFile::NpzFile(const std::filesystem::path& path)
    : path_(path), zip_(std::make_unique<Archive>()) {
  int err = 0;
  zip_->zip = zip_open(path.c_str(), ZIP_RDONLY, &err);
  if (!zip_->zip) {
    zip_error_t e;
    zip_error_init_with_code(&e, err);
    const std::string why = zip_error_strerror(&e);
    zip_error_fini(&e);
    fail(path.string() + ": not a readable .npz (zip) archive: " + why);
  }
}

NpzFile::~NpzFile() = default;

std::vector<std::string> NpzFile::names() const {
  std::vector<std::string> out;
  const zip_int64_t n = zip_get_num_entries(zip_->zip, 0);
  for (zip_int64_t i = 0; i < n; ++i) {
    const char* name = zip_get_name(zip_->zip, zip_uint64_t(i), 0);
    std::string s = name ? name : "";
    if (s.size() > 4 && s.compare(s.size() - 4, 4, ".npy") == 0)
      out.push_back(s.substr(0, s.size() - 4));
  }
  return out;
}

bool NpzFile::has(const std::string& name) const {
  return zip_name_locate(zip_->zip, (name + ".npy").c_str(), 0) >= 0;
}

NpyArray NpzFile::array(const std::string& name) const {
  const std::string what = path_.string() + ": array '" + name + "'";
  const zip_int64_t index = zip_name_locate(zip_->zip, (name + ".npy").c_str(), 0);
  check(index >= 0, [&] { return what + " is missing"; });
  zip_stat_t st;
  zip_stat_init(&st);
  check(zip_stat_index(zip_->zip, zip_uint64_t(index), 0, &st) == 0 && (st.valid & ZIP_STAT_SIZE),
        [&] { return what + ": unreadable zip entry"; });
  // The size the archive claims, bounded as every input is, before anything is allocated.
  check(st.size <= max_input_bytes(), [&] {
    return what + ": " + std::to_string(st.size) + " bytes, more than " +
           std::to_string(max_input_bytes()) + " (CASG_MAX_INPUT_BYTES raises the limit)";
  });
  zip_file_t* f = zip_fopen_index(zip_->zip, zip_uint64_t(index), 0);
  check(f != nullptr, [&] { return what + ": " + zip_strerror(zip_->zip); });
  std::string bytes(size_t(st.size), '\0');
  zip_int64_t got = zip_fread(f, bytes.data(), st.size);
  // libzip checks the CRC when a read reaches the member's end, so read once past it.
  char past = 0;
  const zip_int64_t end = got >= 0 && zip_uint64_t(got) == st.size ? zip_fread(f, &past, 1) : 0;
  const std::string why = got < 0 || end < 0 ? zip_file_strerror(f) : "";
  zip_fclose(f);
  check(got >= 0 && zip_uint64_t(got) == st.size && end == 0, [&] {
    return what + ": damaged (" + (!why.empty() ? why : "not the size its zip entry says") + ")";
  });
  return parse_npy(bytes, what);
}

namespace {

// A float member's values, read as its own dtype (float64 is not narrowed, so a large finite
// double is not mistaken for inf), checked finite: "x.npz: array 'poses': row 3, column 2 is nan".
template <class T>
void check_finite_member(const char* data, size_t count, size_t width, const std::string& what) {
  std::vector<T> values(count);
  if (count) std::memcpy(values.data(), data, count * sizeof(T));
  check_finite_rows(values, width, what, "row", "column");
}

void check_finite_member(const NpzMember& m, const std::filesystem::path& path) {
  // Only float members can hold NaN; strings ('<U9') and integers are not parsed.
  const std::string descr = "'descr': '";
  const size_t at = m.npy.find(descr);
  if (at == std::string::npos || at + descr.size() + 1 >= m.npy.size() ||
      m.npy[at + descr.size() + 1] != 'f')
    return;
  const std::string what = path.string() + ": array '" + m.name + "'";
  const NpyHeader h = parse_npy_header(m.npy, what);
  const size_t width = h.shape.empty() ? 1 : size_t(h.shape.back());
  const char* data = m.npy.data() + h.data_offset;
  if (h.item == 4)
    check_finite_member<float>(data, h.count, width, what);
  else
    check_finite_member<double>(data, h.count, width, what);
}

}  // namespace

void write_npz(const std::filesystem::path& path, const std::vector<NpzMember>& members) {
  for (const NpzMember& m : members) check_finite_member(m, path);
  // Built in memory, then written as any output is.
  zip_error_t err;
  zip_error_init(&err);
  zip_source_t* buffer = zip_source_buffer_create(nullptr, 0, 0, &err);
  check(buffer != nullptr, path.string() + ": cannot create a zip archive in memory");
  zip_source_keep(buffer);  // outlives the archive, which frees its reference on close
  zip_t* zip = zip_open_from_source(buffer, ZIP_TRUNCATE, &err);
  const auto fail_with = [&](const std::string& why) {
    if (zip) zip_discard(zip);
    zip_source_free(buffer);
    fail(path.string() + ": cannot write the .npz: " + why);
  };
  if (!zip) fail_with(zip_error_strerror(&err));
  for (const NpzMember& m : members) {
    zip_source_t* s = zip_source_buffer(zip, m.npy.data(), m.npy.size(), 0);  // kept until close
    const zip_int64_t index =
        s ? zip_file_add(zip, (m.name + ".npy").c_str(), s, ZIP_FL_ENC_UTF_8) : -1;
    if (index < 0) {
      if (s) zip_source_free(s);
      fail_with(zip_strerror(zip));
    }
    if (zip_set_file_compression(zip, zip_uint64_t(index), ZIP_CM_STORE, 0) != 0)
      fail_with(zip_strerror(zip));
  }
  if (zip_close(zip) != 0) fail_with(zip_strerror(zip));
  zip = nullptr;
  std::string bytes;
  if (zip_source_open(buffer) == 0) {
    zip_source_seek(buffer, 0, SEEK_END);
    const zip_int64_t size = zip_source_tell(buffer);
    zip_source_seek(buffer, 0, SEEK_SET);
    if (size > 0) {
      bytes.resize(size_t(size));
      if (zip_source_read(buffer, bytes.data(), zip_uint64_t(size)) != size) bytes.clear();
    }
    zip_source_close(buffer);
  }
  zip_source_free(buffer);
  check(!bytes.empty(), path.string() + ": cannot write the .npz: the archive came back empty");
  write_file_atomic(path, bytes);
}

}  // namespace casg::io
