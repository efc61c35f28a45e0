#include "fluidbed/h5/h5.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace fb::h5 {

herr_t Id::reset(hid_t h) {
  herr_t st = 0;
  if (h_ >= 0) {
    switch (H5Iget_type(h_)) {
    case H5I_FILE: st = H5Fclose(h_); break;
    case H5I_GROUP: st = H5Gclose(h_); break;
    case H5I_DATASET: st = H5Dclose(h_); break;
    case H5I_DATASPACE: st = H5Sclose(h_); break;
    case H5I_ATTR: st = H5Aclose(h_); break;
    case H5I_DATATYPE: st = H5Tclose(h_); break;
    case H5I_GENPROP_LST: st = H5Pclose(h_); break;
    default: break;
    }
  }
  h_ = h;
  return st;
}

void silence_error_printing() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

namespace {

herr_t collect_error(unsigned n, const H5E_error2_t *e, void *data) {
  auto *v = static_cast<std::vector<std::string> *>(data);
  if (e->desc && *e->desc) v->push_back(e->desc);
  return 0;
}

} // namespace

std::string error_stack() {
  std::vector<std::string> descs;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect_error, &descs); // innermost (most specific) first
  H5Eclear2(H5E_DEFAULT);
  std::string s;
  for (size_t i = 0; i < descs.size() && i < 2; ++i) s += (i ? "; " : "") + descs[i];
  return s.empty() ? "no HDF5 detail" : "HDF5: " + s;
}

std::string shape_text(const std::vector<hsize_t> &dims) {
  if (dims.empty()) return "scalar";
  std::string s;
  for (auto d : dims) s += "[" + std::to_string((unsigned long long)d) + "]";
  return s;
}

// ---------------------------------------------------------------------------------------------------------------
uint64_t file_bytes_bound(uint64_t raw_bytes, size_t n_objects, size_t n_attributes) {
  // measured: a checkpoint of 82 attributes in 13 objects holds 12.5 KB of metadata; this allows 4 times that
  return raw_bytes + 16384 + 1024 * (uint64_t)n_objects + 256 * (uint64_t)n_attributes;
}

std::string human_bytes(double b) {
  const char *u[] = {"B", "KB", "MB", "GB", "TB", "PB"};
  int i = 0;
  while (b >= 1000 && i < 5) b /= 1000, ++i;
  char s[32];
  std::snprintf(s, sizeof s, "%.3g %s", b, u[i]);
  return s;
}

namespace {

std::string directory_of(const std::string &path) {
  const size_t p = path.rfind('/');
  return p == std::string::npos ? "." : p == 0 ? "/" : path.substr(0, p);
}

// Free bytes (for an unprivileged writer) of the file system holding path's directory; -1 when unknown.
double free_bytes(const std::string &path) {
  struct statvfs sv;
  if (::statvfs(directory_of(path).c_str(), &sv) != 0) return -1;
  return (double)sv.f_bavail * (double)sv.f_frsize;
}

bool reservation_wanted() {
  const char *e = std::getenv("FLUIDBED_IO_RESERVE");
  return !(e && std::strcmp(e, "0") == 0);
}

// Rank 0: creates path empty and claims bytes for it, its size staying 0 (HDF5's truncating create then keeps the
// claim). Returns "" or why the file cannot be written.
std::string reserve_space(const std::string &path, uint64_t bytes) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return std::strerror(errno);
  const int rc = ::fallocate(fd, FALLOC_FL_KEEP_SIZE, 0, (off_t)bytes);
  const int e = errno;
  ::close(fd);
  const double avail = free_bytes(path);
  const std::string need = "it needs about " + human_bytes((double)bytes) + ", the file system of '" +
                           directory_of(path) + "' has " + (avail >= 0 ? human_bytes(avail) : "an unknown amount") +
                           " free";
  if (rc == 0) return "";
  if (e != EOPNOTSUPP && e != ENOSYS) return std::string(std::strerror(e)) + " (" + need + ")";
  // no reservation on this file system: the free space at least
  if (avail >= 0 && avail < (double)bytes) return std::string(std::strerror(ENOSPC)) + " (" + need + ")";
  return "";
}

// Rank 0, after a complete close: gives back the claimed bytes the file did not use.
void release_unused(const std::string &path, uint64_t reserved) {
  const int fd = ::open(path.c_str(), O_WRONLY);
  if (fd < 0) return;
  struct stat st;
  if (::fstat(fd, &st) == 0 && (uint64_t)st.st_size < reserved &&
      ::fallocate(fd, FALLOC_FL_PUNCH_HOLE | FALLOC_FL_KEEP_SIZE, st.st_size, (off_t)(reserved - st.st_size)) != 0)
    if (::ftruncate(fd, st.st_size) != 0) { /* the claim stays: only space, the file is complete */
    }
  ::close(fd);
}

} // namespace

File::~File() {
  if (writing_ && file_.valid()) abandon();
  xfer_.reset();
  file_.reset(); // errors at destruction cannot be reported; close() reports them
}

void File::abandon() {
  int rank = 0;
  MPI_Comm_rank(comm_, &rank);
  // what was written goes: the close's metadata writes (a few pages) then find room on a full disk
  if (rank == 0 && ::truncate(path_.c_str(), 0) != 0) { /* a file that is gone needs no room */
  }
  MPI_Barrier(comm_);
  xfer_.reset();
  file_.reset();
  H5Eclear2(H5E_DEFAULT);
  writing_ = false;
}

std::string File::write_error_tail() const {
  const double avail = free_bytes(path_);
  const std::string where = "the file system of '" + directory_of(path_) + "' has " +
                            (avail >= 0 ? human_bytes(avail) : "an unknown amount") + " free";
  const std::string s = avail >= 0 && avail < 1e6 ? "; no space left on the device: " + where
                                                   : "; disk full or quota? (" + where + ")";
  return note_.empty() ? s : s + ". " + note_;
}

PetscErrorCode File::create(MPI_Comm comm, const std::string &path, uint64_t reserve, const std::string &note) {
  PetscFunctionBeginUser;
  PetscCall(close());
  silence_error_printing();
  comm_ = comm;
  path_ = path;
  note_ = note;
  reserved_ = 0;
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm, &rank));
  if (reserve > 0 && reservation_wanted()) {
    const std::string why = rank == 0 ? reserve_space(path, reserve) : "";
    PetscCall(collective_check(comm, why.empty(),
                               "cannot write '" + path + "': " + why + (note.empty() ? "" : ". " + note),
                               PETSC_ERR_FILE_WRITE));
    reserved_ = reserve;
  }
  Id fapl(H5Pcreate(H5P_FILE_ACCESS));
  PetscCheck(fapl.valid() && H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL) >= 0, comm, PETSC_ERR_LIB,
             "HDF5 file '%s': cannot set up MPI-IO access (%s). Is the HDF5 library the parallel (openmpi) build?",
             path.c_str(), error_stack().c_str());
  H5Pset_coll_metadata_write(fapl.get(), 1); // metadata written collectively: fewer small writes on parallel FS
  file_.reset(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()));
  std::string why = file_.valid() ? "" : error_stack();
  PetscCall(collective_check(comm, file_.valid(),
                             "HDF5 file '" + path + "' cannot be created (" + why +
                                 "): check that the directory exists, is writable and has space" +
                                 (note.empty() ? "" : ". " + note),
                             PETSC_ERR_FILE_OPEN));
  writing_ = true;
  xfer_.reset(H5Pcreate(H5P_DATASET_XFER));
  PetscCheck(xfer_.valid() && H5Pset_dxpl_mpio(xfer_.get(), H5FD_MPIO_COLLECTIVE) >= 0, comm, PETSC_ERR_LIB,
             "HDF5 file '%s': cannot set collective transfers (%s)", path.c_str(), error_stack().c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode File::open_read(MPI_Comm comm, const std::string &path) {
  PetscFunctionBeginUser;
  PetscCall(close());
  silence_error_printing();
  comm_ = comm;
  path_ = path;
  note_.clear();
  reserved_ = 0;
  struct stat st;
  bool exists = ::stat(path.c_str(), &st) == 0;
  PetscCall(collective_check(comm, exists, "HDF5 file '" + path + "' does not exist (" + std::strerror(errno) + ")",
                             PETSC_ERR_FILE_OPEN));
  PetscCall(collective_check(comm, S_ISREG(st.st_mode), "'" + path + "' is not a regular file",
                             PETSC_ERR_FILE_OPEN));
  Id fapl(H5Pcreate(H5P_FILE_ACCESS));
  PetscCheck(fapl.valid() && H5Pset_fapl_mpio(fapl.get(), comm, MPI_INFO_NULL) >= 0, comm, PETSC_ERR_LIB,
             "HDF5 file '%s': cannot set up MPI-IO access (%s)", path.c_str(), error_stack().c_str());
  file_.reset(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()));
  std::string why = file_.valid() ? "" : error_stack();
  PetscCall(collective_check(comm, file_.valid(),
                             "'" + path + "' cannot be opened as an HDF5 file (" + why +
                                 "): it is truncated (a run stopped while writing it?), still being written, or "
                                 "not HDF5",
                             PETSC_ERR_FILE_OPEN));
  xfer_.reset(H5Pcreate(H5P_DATASET_XFER));
  PetscCheck(xfer_.valid() && H5Pset_dxpl_mpio(xfer_.get(), H5FD_MPIO_COLLECTIVE) >= 0, comm, PETSC_ERR_LIB,
             "HDF5 file '%s': cannot set collective transfers (%s)", path.c_str(), error_stack().c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode File::close() {
  PetscFunctionBeginUser;
  if (!file_.valid()) PetscFunctionReturn(PETSC_SUCCESS);
  if (writing_) {
    // Flush first: a failed H5Fclose cannot be undone (its id dangles), a failed flush can (abandon, then close).
    const herr_t fl = H5Fflush(file_.get(), H5F_SCOPE_LOCAL);
    const std::string why = fl < 0 ? error_stack() : "";
    int mine = fl >= 0, all = 0;
    PetscCallMPI(MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, comm_));
    if (!all) {
      const std::string msg = "HDF5 file '" + path_ + "': writing its metadata failed (" + why + ")" + write_error_tail();
      abandon();
      PetscCall(collective_check(comm_, fl >= 0, msg, PETSC_ERR_FILE_WRITE));
    }
  }
  xfer_.reset();
  herr_t st = file_.reset();
  std::string why = st < 0 ? error_stack() : "";
  const bool wrote = writing_;
  writing_ = false;
  PetscCall(collective_check(comm_, st >= 0, "HDF5 file '" + path_ + "': closing failed (" + why +
                                                  "); the file may be incomplete" + write_error_tail(),
                             PETSC_ERR_FILE_WRITE));
  PetscMPIInt rank;
  PetscCallMPI(MPI_Comm_rank(comm_, &rank));
  if (wrote && reserved_ > 0 && rank == 0) release_unused(path_, reserved_);
  reserved_ = 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
double peek_double(const std::string &path, std::initializer_list<const char *> objects, const char *name,
                   const char *link, bool *has_link) {
  double t = std::nan("");
  if (has_link) *has_link = false;
  H5E_auto2_t func;
  void *data;
  H5Eget_auto2(H5E_DEFAULT, &func, &data);
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  if (f >= 0) {
    for (const char *obj : objects) {
      const hid_t a = H5Aopen_by_name(f, obj, name, H5P_DEFAULT, H5P_DEFAULT);
      if (a < 0) continue;
      double v;
      if (H5Aread(a, H5T_NATIVE_DOUBLE, &v) >= 0) t = v;
      H5Aclose(a);
      break;
    }
    if (link && has_link) *has_link = H5Lexists(f, link, H5P_DEFAULT) > 0;
    H5Fclose(f);
  }
  H5Eset_auto2(H5E_DEFAULT, func, data);
  return t;
}

bool link_exists(const File &f, const std::string &path) {
  if (path.empty() || path == "/") return true;
  size_t pos = 0;
  while (true) {
    pos = path.find('/', pos + 1);
    std::string prefix = path.substr(0, pos);
    if (!prefix.empty() && prefix != "/" && H5Lexists(f.id(), prefix.c_str(), H5P_DEFAULT) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      return false;
    }
    if (pos == std::string::npos) return true;
  }
}

PetscErrorCode create_group(const File &f, const std::string &path) {
  PetscFunctionBeginUser;
  if (link_exists(f, path)) PetscFunctionReturn(PETSC_SUCCESS);
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Id g(H5Gcreate2(f.id(), path.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT));
  // every write agrees: HDF5's parallel metadata must stay the same on every rank
  PetscCall(collective_check(f.comm(), g.valid(),
                             g.valid() ? "" : "HDF5 file '" + f.path() + "': cannot create group " + path + " (" +
                                                  error_stack() + ")" + f.write_error_tail(),
                             PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode dataset_shape(const File &f, const std::string &path, std::vector<hsize_t> *dims, H5T_class_t *cls) {
  PetscFunctionBeginUser;
  PetscCheck(link_exists(f, path), f.comm(), PETSC_ERR_FILE_UNEXPECTED, "HDF5 file '%s': dataset %s is missing",
             f.path().c_str(), path.c_str());
  H5O_info_t oinfo;
  PetscCheck(H5Oget_info_by_name(f.id(), path.c_str(), &oinfo, H5P_DEFAULT) >= 0 && oinfo.type == H5O_TYPE_DATASET,
             f.comm(), PETSC_ERR_FILE_UNEXPECTED, "HDF5 file '%s': %s is not a dataset", f.path().c_str(),
             path.c_str());
  Id d(H5Dopen2(f.id(), path.c_str(), H5P_DEFAULT));
  PetscCheck(d.valid(), f.comm(), PETSC_ERR_FILE_READ, "HDF5 file '%s': cannot open dataset %s (%s)",
             f.path().c_str(), path.c_str(), error_stack().c_str());
  Id space(H5Dget_space(d.get()));
  int nd = space.valid() ? H5Sget_simple_extent_ndims(space.get()) : -1;
  PetscCheck(nd >= 0, f.comm(), PETSC_ERR_FILE_READ, "HDF5 file '%s': dataset %s has no readable dataspace (%s)",
             f.path().c_str(), path.c_str(), error_stack().c_str());
  dims->assign(nd, 0);
  if (nd) H5Sget_simple_extent_dims(space.get(), dims->data(), nullptr);
  Id type(H5Dget_type(d.get()));
  *cls = type.valid() ? H5Tget_class(type.get()) : H5T_NO_CLASS;
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
namespace {

// Opens the object an attribute lives on.
PetscErrorCode open_object(const File &f, const std::string &obj, Id *o) {
  PetscFunctionBeginUser;
  PetscCheck(link_exists(f, obj), f.comm(), PETSC_ERR_FILE_UNEXPECTED, "HDF5 file '%s': %s is missing",
             f.path().c_str(), obj.c_str());
  o->reset(H5Oopen(f.id(), obj.c_str(), H5P_DEFAULT));
  PetscCheck(o->valid(), f.comm(), PETSC_ERR_FILE_READ, "HDF5 file '%s': cannot open %s (%s)", f.path().c_str(),
             obj.c_str(), error_stack().c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_attr_raw(const File &f, const std::string &obj, const std::string &name, hid_t ftype,
                              hid_t mtype, const void *v, size_t n) {
  PetscFunctionBeginUser;
  Id o;
  PetscCall(open_object(f, obj, &o));
  if (H5Aexists(o.get(), name.c_str()) > 0) H5Adelete(o.get(), name.c_str()); // rewrite in place
  hsize_t dim = n;
  Id space(n == 1 ? H5Screate(H5S_SCALAR) : H5Screate_simple(1, &dim, nullptr));
  Id a(H5Acreate2(o.get(), name.c_str(), ftype, space.get(), H5P_DEFAULT, H5P_DEFAULT));
  const bool ok = a.valid() && H5Awrite(a.get(), mtype, v) >= 0;
  PetscCall(collective_check(f.comm(), ok,
                             ok ? "" : "HDF5 file '" + f.path() + "': cannot write attribute " + name + " on " + obj +
                                           " (" + error_stack() + ")" + f.write_error_tail(),
                             PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_attr_raw(const File &f, const std::string &obj, const std::string &name, hid_t mtype,
                             bool integer, void *v, size_t n) {
  PetscFunctionBeginUser;
  Id o;
  PetscCall(open_object(f, obj, &o));
  htri_t has = H5Aexists(o.get(), name.c_str());
  PetscCheck(has > 0, f.comm(), PETSC_ERR_FILE_UNEXPECTED, "HDF5 file '%s': attribute '%s' on %s is missing",
             f.path().c_str(), name.c_str(), obj.c_str());
  Id a(H5Aopen(o.get(), name.c_str(), H5P_DEFAULT));
  Id space(a.valid() ? H5Aget_space(a.get()) : -1);
  Id type(a.valid() ? H5Aget_type(a.get()) : -1);
  PetscCheck(a.valid() && space.valid() && type.valid(), f.comm(), PETSC_ERR_FILE_READ,
             "HDF5 file '%s': cannot open attribute '%s' on %s (%s)", f.path().c_str(), name.c_str(), obj.c_str(),
             error_stack().c_str());
  H5T_class_t cls = H5Tget_class(type.get());
  bool ok_class = integer ? cls == H5T_INTEGER : (cls == H5T_FLOAT || cls == H5T_INTEGER);
  PetscCheck(ok_class, f.comm(), PETSC_ERR_FILE_UNEXPECTED,
             "HDF5 file '%s': attribute '%s' on %s has the wrong type (expected %s)", f.path().c_str(),
             name.c_str(), obj.c_str(), integer ? "an integer" : "a number");
  hssize_t np = H5Sget_simple_extent_npoints(space.get());
  PetscCheck(np == (hssize_t)n, f.comm(), PETSC_ERR_FILE_UNEXPECTED,
             "HDF5 file '%s': attribute '%s' on %s holds %lld values, expected %zu", f.path().c_str(), name.c_str(),
             obj.c_str(), (long long)np, n);
  PetscCheck(H5Aread(a.get(), mtype, v) >= 0, f.comm(), PETSC_ERR_FILE_READ,
             "HDF5 file '%s': cannot read attribute '%s' on %s (%s)", f.path().c_str(), name.c_str(), obj.c_str(),
             error_stack().c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name, const double *v,
                               size_t n) {
  return write_attr_raw(f, obj, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, n);
}
PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name, const int64_t *v,
                               size_t n) {
  return write_attr_raw(f, obj, name, H5T_STD_I64LE, H5T_NATIVE_INT64, v, n);
}
PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name, const int *v,
                               size_t n) {
  return write_attr_raw(f, obj, name, H5T_STD_I32LE, H5T_NATIVE_INT, v, n);
}

PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name,
                               const std::string &v) {
  PetscFunctionBeginUser;
  // Fixed-length, NUL-terminated: readable by h5dump, h5py and ParaView without variable-length machinery.
  Id type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), v.size() + 1);
  H5Tset_strpad(type.get(), H5T_STR_NULLTERM);
  PetscCall(write_attr_raw(f, obj, name, type.get(), type.get(), v.c_str(), 1));
  PetscFunctionReturn(PETSC_SUCCESS);
}

bool has_attribute(const File &f, const std::string &obj, const std::string &name) {
  if (!link_exists(f, obj)) return false;
  htri_t r = H5Aexists_by_name(f.id(), obj.c_str(), name.c_str(), H5P_DEFAULT);
  if (r < 0) H5Eclear2(H5E_DEFAULT);
  return r > 0;
}

PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, double *v, size_t n) {
  return read_attr_raw(f, obj, name, H5T_NATIVE_DOUBLE, false, v, n);
}
PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, int64_t *v,
                              size_t n) {
  return read_attr_raw(f, obj, name, H5T_NATIVE_INT64, true, v, n);
}
PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, int *v, size_t n) {
  return read_attr_raw(f, obj, name, H5T_NATIVE_INT, true, v, n);
}

namespace {
// Reads a string attribute from an open attribute id; returns "" in *err on success.
std::string read_string(hid_t a, std::string *out) {
  Id type(H5Aget_type(a));
  Id space(H5Aget_space(a));
  if (!type.valid() || !space.valid()) return "cannot open (" + error_stack() + ")";
  if (H5Tget_class(type.get()) != H5T_STRING) return "is not a string";
  if (H5Sget_simple_extent_npoints(space.get()) != 1) return "is not a single string";
  if (H5Tis_variable_str(type.get()) > 0) {
    Id mem(H5Tcopy(H5T_C_S1));
    H5Tset_size(mem.get(), H5T_VARIABLE);
    H5Tset_cset(mem.get(), H5Tget_cset(type.get())); // ASCII or UTF-8 (h5py): HDF5 does not convert between them
    char *s = nullptr;
    if (H5Aread(a, mem.get(), &s) < 0) return "cannot be read (" + error_stack() + ")";
    *out = s ? s : "";
    H5free_memory(s);
    return "";
  }
  size_t size = H5Tget_size(type.get());
  std::vector<char> buf(size + 1, '\0');
  Id mem(H5Tcopy(H5T_C_S1));
  H5Tset_size(mem.get(), size);
  H5Tset_strpad(mem.get(), H5Tget_strpad(type.get()));
  H5Tset_cset(mem.get(), H5Tget_cset(type.get()));
  if (H5Aread(a, mem.get(), buf.data()) < 0) return "cannot be read (" + error_stack() + ")";
  *out = std::string(buf.data(), strnlen(buf.data(), size));
  return "";
}

herr_t collect_name(hid_t, const char *name, const H5A_info_t *, void *data) {
  static_cast<std::vector<std::string> *>(data)->push_back(name);
  return 0;
}
} // namespace

PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, std::string *v) {
  PetscFunctionBeginUser;
  Id o;
  PetscCall(open_object(f, obj, &o));
  PetscCheck(H5Aexists(o.get(), name.c_str()) > 0, f.comm(), PETSC_ERR_FILE_UNEXPECTED,
             "HDF5 file '%s': attribute '%s' on %s is missing", f.path().c_str(), name.c_str(), obj.c_str());
  Id a(H5Aopen(o.get(), name.c_str(), H5P_DEFAULT));
  std::string err = a.valid() ? read_string(a.get(), v) : "cannot be opened";
  PetscCheck(err.empty(), f.comm(), PETSC_ERR_FILE_UNEXPECTED, "HDF5 file '%s': attribute '%s' on %s %s",
             f.path().c_str(), name.c_str(), obj.c_str(), err.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_string_attributes(const File &f, const std::string &obj,
                                      std::vector<std::pair<std::string, std::string>> *out) {
  PetscFunctionBeginUser;
  Id o;
  PetscCall(open_object(f, obj, &o));
  std::vector<std::string> names;
  hsize_t idx = 0;
  PetscCheck(H5Aiterate2(o.get(), H5_INDEX_NAME, H5_ITER_INC, &idx, collect_name, &names) >= 0, f.comm(),
             PETSC_ERR_FILE_READ, "HDF5 file '%s': cannot list the attributes of %s (%s)", f.path().c_str(),
             obj.c_str(), error_stack().c_str());
  out->clear();
  for (const auto &n : names) {
    std::string v;
    PetscCall(read_attribute(f, obj, n, &v));
    out->emplace_back(n, v);
  }
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
namespace {

// Creates a dataset of the given dims and writes this rank's hyperslab (start, count) collectively.
PetscErrorCode write_slab(const File &f, const std::string &path, hid_t ftype, hid_t mtype,
                          const std::vector<hsize_t> &dims, const std::vector<hsize_t> &start,
                          const std::vector<hsize_t> &count, const void *data) {
  PetscFunctionBeginUser;
  const int nd = (int)dims.size();
  Id space(H5Screate_simple(nd, dims.data(), nullptr));
  Id lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  Id dcpl(H5Pcreate(H5P_DATASET_CREATE));
  H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER); // every element is written: skip the fill pass
  if (link_exists(f, path)) H5Ldelete(f.id(), path.c_str(), H5P_DEFAULT);
  Id d(H5Dcreate2(f.id(), path.c_str(), ftype, space.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT));
  PetscCall(collective_check(f.comm(), d.valid(),
                             d.valid() ? "" : "HDF5 file '" + f.path() + "': cannot create dataset " + path + " " +
                                                  shape_text(dims) + " (" + error_stack() + ")" + f.write_error_tail(),
                             PETSC_ERR_FILE_WRITE));
  // An empty dataset has no storage to write to (HDF5 rejects even an empty collective write into it); every
  // rank knows the global dims, so all skip together.
  hsize_t total = 1;
  for (auto g : dims) total *= g;
  if (total == 0) PetscFunctionReturn(PETSC_SUCCESS);
  Id fspace(H5Dget_space(d.get()));
  hsize_t nelem = 1;
  for (auto c : count) nelem *= c;
  std::vector<hsize_t> mdims(count);
  for (auto &m : mdims) m = std::max<hsize_t>(m, 1);
  Id mspace(H5Screate_simple(nd, mdims.data(), nullptr));
  if (nelem) {
    H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  } else {
    H5Sselect_none(fspace.get());
    H5Sselect_none(mspace.get());
  }
  double dummy = 0;
  herr_t st = H5Dwrite(d.get(), mtype, mspace.get(), fspace.get(), f.xfer(), data ? data : &dummy);
  std::string why = st < 0 ? error_stack() : "";
  PetscCall(collective_check(f.comm(), st >= 0,
                             st >= 0 ? "" : "HDF5 file '" + f.path() + "': writing dataset " + path + " failed (" + why +
                                                ")" + f.write_error_tail(),
                             PETSC_ERR_FILE_WRITE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_slab(const File &f, const std::string &path, hid_t mtype, const std::vector<hsize_t> &start,
                         const std::vector<hsize_t> &count, void *data) {
  PetscFunctionBeginUser;
  Id d(H5Dopen2(f.id(), path.c_str(), H5P_DEFAULT));
  PetscCheck(d.valid(), f.comm(), PETSC_ERR_FILE_READ, "HDF5 file '%s': cannot open dataset %s (%s)",
             f.path().c_str(), path.c_str(), error_stack().c_str());
  const int nd = (int)count.size();
  Id fspace(H5Dget_space(d.get()));
  if (H5Sget_simple_extent_npoints(fspace.get()) == 0) PetscFunctionReturn(PETSC_SUCCESS); // nothing stored
  hsize_t nelem = 1;
  for (auto c : count) nelem *= c;
  std::vector<hsize_t> mdims(count);
  for (auto &m : mdims) m = std::max<hsize_t>(m, 1);
  Id mspace(H5Screate_simple(nd, mdims.data(), nullptr));
  if (nelem) {
    H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(), nullptr);
  } else {
    H5Sselect_none(fspace.get());
    H5Sselect_none(mspace.get());
  }
  double dummy = 0;
  herr_t st = H5Dread(d.get(), mtype, mspace.get(), fspace.get(), f.xfer(), data ? data : &dummy);
  std::string why = st < 0 ? error_stack() : "";
  PetscCall(collective_check(f.comm(), st >= 0,
                             "HDF5 file '" + f.path() + "': reading dataset " + path + " failed (" + why +
                                 "); the file may be truncated or damaged",
                             PETSC_ERR_FILE_READ));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode check_rows_local(const File &f, const std::string &path, int64_t n_rows, int64_t row0, int64_t n) {
  PetscFunctionBeginUser;
  bool ok = row0 >= 0 && n >= 0 && row0 + n <= n_rows;
  PetscCall(collective_check(f.comm(), ok,
                             "HDF5 file '" + f.path() + "': rows [" + std::to_string(row0) + ", " +
                                 std::to_string(row0 + n) + ") of dataset " + path + " lie outside its " +
                                 std::to_string(n_rows) + " rows",
                             PETSC_ERR_ARG_OUTOFRANGE));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode write_rows_raw(const File &f, const std::string &path, hid_t ftype, hid_t mtype, int64_t n_rows,
                              int width, int64_t row0, int64_t n, const void *data) {
  PetscFunctionBeginUser;
  PetscCall(check_rows_local(f, path, n_rows, row0, n));
  std::vector<hsize_t> dims{(hsize_t)n_rows}, start{(hsize_t)row0}, count{(hsize_t)n};
  if (width > 0) dims.push_back(width), start.push_back(0), count.push_back(width);
  PetscCall(write_slab(f, path, ftype, mtype, dims, start, count, data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_rows_raw(const File &f, const std::string &path, hid_t mtype, bool integer, int width,
                             int64_t row0, int64_t n, void *data) {
  PetscFunctionBeginUser;
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCall(dataset_shape(f, path, &dims, &cls));
  std::string expect = width > 0 ? "[N][" + std::to_string(width) + "]" : "[N]";
  bool shape_ok = dims.size() == (width > 0 ? 2u : 1u) && (width == 0 || dims[1] == (hsize_t)width);
  PetscCheck(shape_ok, f.comm(), PETSC_ERR_FILE_UNEXPECTED, "HDF5 file '%s': dataset %s has shape %s, expected %s",
             f.path().c_str(), path.c_str(), shape_text(dims).c_str(), expect.c_str());
  PetscCheck(cls == (integer ? H5T_INTEGER : H5T_FLOAT), f.comm(), PETSC_ERR_FILE_UNEXPECTED,
             "HDF5 file '%s': dataset %s holds %s, expected %s", f.path().c_str(), path.c_str(),
             cls == H5T_INTEGER ? "integers" : (cls == H5T_FLOAT ? "floating-point numbers" : "non-numeric data"),
             integer ? "integers" : "floating-point numbers");
  PetscCall(check_rows_local(f, path, (int64_t)dims[0], row0, n));
  std::vector<hsize_t> start{(hsize_t)row0}, count{(hsize_t)n};
  if (width > 0) start.push_back(0), count.push_back(width);
  PetscCall(read_slab(f, path, mtype, start, count, data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace

PetscErrorCode write_rows(const File &f, const std::string &path, int64_t n_rows, int width, int64_t row0, int64_t n,
                          const double *data) {
  return write_rows_raw(f, path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, n_rows, width, row0, n, data);
}
PetscErrorCode write_rows(const File &f, const std::string &path, int64_t n_rows, int width, int64_t row0, int64_t n,
                          const int64_t *data) {
  return write_rows_raw(f, path, H5T_STD_I64LE, H5T_NATIVE_INT64, n_rows, width, row0, n, data);
}
PetscErrorCode read_rows(const File &f, const std::string &path, int width, int64_t row0, int64_t n, double *data) {
  return read_rows_raw(f, path, H5T_NATIVE_DOUBLE, false, width, row0, n, data);
}
PetscErrorCode read_rows(const File &f, const std::string &path, int width, int64_t row0, int64_t n, int64_t *data) {
  return read_rows_raw(f, path, H5T_NATIVE_INT64, true, width, row0, n, data);
}

namespace {
std::vector<hsize_t> with_dof(Box3 b, int dof, hsize_t last) {
  std::vector<hsize_t> v(b.begin(), b.end());
  if (dof > 1) v.push_back(last);
  return v;
}
} // namespace

PetscErrorCode write_block(const File &f, const std::string &path, Box3 global, int dof, Box3 lo, Box3 count,
                           const double *data) {
  PetscFunctionBeginUser;
  bool ok = true;
  for (int d = 0; d < 3; ++d) ok = ok && lo[d] + count[d] <= global[d];
  PetscCall(collective_check(f.comm(), ok, "HDF5 file '" + f.path() + "': block of " + path + " lies outside " +
                                               shape_text(with_dof(global, 1, 0)),
                             PETSC_ERR_ARG_OUTOFRANGE));
  PetscCall(write_slab(f, path, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, with_dof(global, dof, dof), with_dof(lo, dof, 0),
                       with_dof(count, dof, dof), data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_block(const File &f, const std::string &path, Box3 global, int dof, Box3 lo, Box3 count,
                          double *data) {
  PetscFunctionBeginUser;
  std::vector<hsize_t> dims;
  H5T_class_t cls;
  PetscCall(dataset_shape(f, path, &dims, &cls));
  std::vector<hsize_t> expect = with_dof(global, dof, dof);
  PetscCheck(dims == expect, f.comm(), PETSC_ERR_FILE_UNEXPECTED,
             "HDF5 file '%s': dataset %s has shape %s, expected %s (from the grid_cells attribute)", f.path().c_str(),
             path.c_str(), shape_text(dims).c_str(), shape_text(expect).c_str());
  PetscCheck(cls == H5T_FLOAT, f.comm(), PETSC_ERR_FILE_UNEXPECTED,
             "HDF5 file '%s': dataset %s does not hold floating-point numbers", f.path().c_str(), path.c_str());
  bool ok = true;
  for (int d = 0; d < 3; ++d) ok = ok && lo[d] + count[d] <= global[d];
  PetscCall(collective_check(f.comm(), ok, "HDF5 file '" + f.path() + "': requested block of " + path +
                                               " lies outside " + shape_text(dims),
                             PETSC_ERR_ARG_OUTOFRANGE));
  PetscCall(read_slab(f, path, H5T_NATIVE_DOUBLE, with_dof(lo, dof, 0), with_dof(count, dof, dof), data));
  PetscFunctionReturn(PETSC_SUCCESS);
}

// ---------------------------------------------------------------------------------------------------------------
PetscErrorCode write_ragged(const File &f, const std::string &group, int64_t n_rows, int64_t row0, int64_t n,
                            const int64_t *counts, int width, const double *values, const std::string &values_name,
                            int64_t *first_record) {
  PetscFunctionBeginUser;
  PetscCheck(width > 0, f.comm(), PETSC_ERR_ARG_WRONG, "write_ragged(%s): record width must be positive",
             group.c_str());
  int64_t local = 0;
  for (int64_t i = 0; i < n; ++i) local += counts[i];
  // Row ranges need not follow rank order: a rank's first record is the number of records held by the ranks
  // whose (disjoint) row ranges start before its own.
  PetscMPIInt size;
  PetscCallMPI(MPI_Comm_size(f.comm(), &size));
  std::vector<int64_t> all_row0(size), all_local(size);
  PetscCallMPI(MPI_Allgather(&row0, 1, MPI_INT64_T, all_row0.data(), 1, MPI_INT64_T, f.comm()));
  PetscCallMPI(MPI_Allgather(&local, 1, MPI_INT64_T, all_local.data(), 1, MPI_INT64_T, f.comm()));
  int64_t first = 0, total = 0;
  for (int r = 0; r < size; ++r) {
    total += all_local[r];
    if (all_row0[r] < row0) first += all_local[r];
  }
  if (first_record) *first_record = first;
  std::vector<int64_t> offset(n);
  int64_t o = first;
  for (int64_t i = 0; i < n; ++i) offset[i] = o, o += counts[i];
  PetscCall(create_group(f, group));
  PetscCall(write_rows(f, group + "/count", n_rows, 0, row0, n, counts));
  PetscCall(write_rows(f, group + "/offset", n_rows, 0, row0, n, offset.data()));
  PetscCall(write_rows(f, group + "/" + values_name, total, width, first, local, values));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode read_ragged(const File &f, const std::string &group, int64_t row0, int64_t n, int width,
                           std::vector<int64_t> *counts, std::vector<double> *values, const std::string &values_name) {
  PetscFunctionBeginUser;
  counts->resize(n);
  std::vector<int64_t> offset(n);
  PetscCall(read_rows(f, group + "/count", 0, row0, n, counts->data()));
  PetscCall(read_rows(f, group + "/offset", 0, row0, n, offset.data()));
  int64_t total = 0;
  bool ok = true;
  for (int64_t i = 0; i < n; ++i) {
    ok = ok && (*counts)[i] >= 0 && offset[i] == offset[0] + total;
    total += (*counts)[i];
  }
  PetscCall(collective_check(f.comm(), ok,
                             "HDF5 file '" + f.path() + "': ragged data " + group +
                                 " is inconsistent (count and offset disagree)"));
  values->resize(total * width);
  PetscCall(read_rows(f, group + "/" + values_name, width, n ? offset[0] : 0, total, values->data()));
  PetscFunctionReturn(PETSC_SUCCESS);
}

PetscErrorCode ragged_first_record(const File &f, const std::string &group, int64_t row0, int64_t n, int64_t *first) {
  PetscFunctionBeginUser;
  int64_t o = 0;
  PetscCall(read_rows(f, group + "/offset", 0, row0, n > 0 ? 1 : 0, &o));
  *first = n > 0 ? o : 0;
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::h5
