#pragma once
// A thin, checked layer over parallel HDF5, shared by snapshots, the mixing tool and (later) checkpoints.
//
// Every call is collective over the File's communicator unless it says otherwise. Every failure becomes a
// PETSc error whose message starts with the file's path and says what is wrong; HDF5's own error-stack
// printing is switched off (it would print from every rank) and its innermost message is appended instead.
// Distributed data is always moved as contiguous row ranges (1-D/2-D) or boxes (3-D cell fields) with
// collective MPI-IO transfers: no rank ever gathers another rank's data.
#include <hdf5.h>
#include <petscsys.h>

#include "fluidbed/core/collective.hpp"
#include "fluidbed/core/petsc_compat.hpp"

#include <array>
#include <initializer_list>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace fb::h5 {

// Owns one HDF5 identifier and closes it with the close call of its kind (file, group, dataset, ...).
class Id {
public:
  Id() = default;
  explicit Id(hid_t h) : h_(h) {}
  ~Id() { reset(); }
  Id(const Id &) = delete;
  Id &operator=(const Id &) = delete;
  Id(Id &&o) noexcept : h_(o.h_) { o.h_ = -1; }
  Id &operator=(Id &&o) noexcept {
    if (this != &o) reset(o.h_), o.h_ = -1;
    return *this;
  }
  hid_t get() const { return h_; }
  bool valid() const { return h_ >= 0; }
  // Closes the held identifier (if any) and takes h; returns the close status (>= 0 on success).
  herr_t reset(hid_t h = -1);

private:
  hid_t h_ = -1;
};

// Turns off HDF5's automatic error printing (idempotent; every File call does it).
void silence_error_printing();
// The most specific messages of HDF5's current error stack ("" when empty), for appending to our errors.
std::string error_stack();

// A size for messages: "229 KB", "2.46 MB" (powers of 1000).
std::string human_bytes(double bytes);

// Shape as text: "[286000][3]", "scalar".
std::string shape_text(const std::vector<hsize_t> &dims);

// fb::collective_check (fluidbed/core/collective.hpp) with a file-format error as the default code.
inline PetscErrorCode collective_check(MPI_Comm comm, bool ok, const std::string &message,
                                       PetscErrorCode code = PETSC_ERR_FILE_UNEXPECTED) {
  return fb::collective_check(comm, ok, message, code);
}

// A generous upper bound of the size of a file holding raw_bytes of datasets in n_objects groups and datasets with
// n_attributes attributes (HDF5's metadata: superblock, object headers, attribute heaps), for File::create.
uint64_t file_bytes_bound(uint64_t raw_bytes, size_t n_objects, size_t n_attributes);

// A full disk. HDF5 cannot take a write error back: a failed metadata flush leaves the ranks in different
// collectives inside H5Fclose (a hang on 2 or more ranks), and a failed H5Fclose leaves a dangling file id that
// crashes H5close at MPI_Finalize. So the space is claimed before HDF5 writes anything: create(..., reserve)
// allocates `reserve` bytes for the file (fallocate, keeping its size 0) and refuses on every rank, naming the
// file, the need and the free space, when they are not there; close() gives back what the file did not use.
// Where the file system cannot reserve (fallocate unsupported, e.g. NFS) the free space is checked instead, and
// a write that still fails is agreed on by every rank and the file abandoned (below).
class File {
public:
  File() = default;
  // A file created for writing and destroyed without close() (an error unwinding) is abandoned: rank 0 truncates
  // it to nothing, so that the close's last metadata writes fit even on a full disk, and the ranks close it
  // together (the caller removes it: it is a temporary name).
  ~File();
  File(const File &) = delete;
  File &operator=(const File &) = delete;

  // Truncates an existing file. reserve: the bytes to claim first (0: none; file_bytes_bound() gives them); note:
  // appended to every write error of this file (what is kept, what to do).
  PetscErrorCode create(MPI_Comm comm, const std::string &path, uint64_t reserve = 0, const std::string &note = "");
  PetscErrorCode open_read(MPI_Comm comm, const std::string &path);
  PetscErrorCode close(); // collective; reports a failing flush (and abandons the file)

  bool is_open() const { return file_.valid(); }
  hid_t id() const { return file_.get(); }
  hid_t xfer() const { return xfer_.get(); } // collective data transfer property list
  MPI_Comm comm() const { return comm_; }
  const std::string &path() const { return path_; }
  // What a failed write of this file says after the HDF5 detail: the free space left where it lives, and the note.
  std::string write_error_tail() const;

private:
  void abandon();
  Id file_, xfer_;
  MPI_Comm comm_ = MPI_COMM_NULL;
  std::string path_, note_;
  bool writing_ = false;
  uint64_t reserved_ = 0;
};

// FLUIDBED_IO_RESERVE=0 in the environment skips the reservation and the free-space check: a disk that another
// program fills while the file is written, for the tests of the unreserved path.

// ---- structure ----
bool link_exists(const File &f, const std::string &path); // true when every component of path exists
// A quiet look at a file on one rank (serial HDF5, HDF5's error printing off): the double attribute `name` of the
// first of `objects` that has it (NaN when the file cannot be opened or none has it), and whether `link` exists.
// For listing a directory's snapshots or checkpoints, where a damaged file is an answer, not an error.
double peek_double(const std::string &path, std::initializer_list<const char *> objects, const char *name,
                   const char *link = nullptr, bool *has_link = nullptr);
PetscErrorCode create_group(const File &f, const std::string &path);
// Dimensions and type class of a dataset; a missing dataset is an error naming it.
PetscErrorCode dataset_shape(const File &f, const std::string &path, std::vector<hsize_t> *dims, H5T_class_t *cls);

// ---- attributes (obj is a group or dataset path, "/" for the root); n == 1 writes a scalar ----
PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name, const double *v,
                               size_t n);
PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name, const int64_t *v,
                               size_t n);
PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name, const int *v,
                               size_t n);
PetscErrorCode write_attribute(const File &f, const std::string &obj, const std::string &name,
                               const std::string &v);
bool has_attribute(const File &f, const std::string &obj, const std::string &name);
// Reads exactly n values (a scalar when n == 1); a missing attribute, another count or a non-numeric type is
// an error naming the attribute. Integers read as int64/int must be stored as integers.
PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, double *v, size_t n);
PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, int64_t *v,
                              size_t n);
PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, int *v, size_t n);
PetscErrorCode read_attribute(const File &f, const std::string &obj, const std::string &name, std::string *v);
// Every attribute of obj as (name, text), in name order; each must be a string (fixed or variable length).
PetscErrorCode read_string_attributes(const File &f, const std::string &obj,
                                      std::vector<std::pair<std::string, std::string>> *out);

// ---- distributed row datasets: shape [n_rows] (width 0) or [n_rows][width]; this rank holds rows
// [row0, row0 + n) contiguously in data. Ranks may hold no rows (n == 0, data may be null). ----
PetscErrorCode write_rows(const File &f, const std::string &path, int64_t n_rows, int width, int64_t row0, int64_t n,
                          const double *data);
PetscErrorCode write_rows(const File &f, const std::string &path, int64_t n_rows, int width, int64_t row0, int64_t n,
                          const int64_t *data);
// Checks the dataset's rank, trailing width, type class and that [row0, row0 + n) lies inside it.
PetscErrorCode read_rows(const File &f, const std::string &path, int width, int64_t row0, int64_t n, double *data);
PetscErrorCode read_rows(const File &f, const std::string &path, int width, int64_t row0, int64_t n, int64_t *data);

// ---- distributed 3-D cell fields, C order [nz][ny][nx] (dof 1) or [nz][ny][nx][dof]; this rank holds the box
// lo .. lo + count (given in (z, y, x) order) contiguously with x (then the dof) fastest. ----
using Box3 = std::array<hsize_t, 3>;
PetscErrorCode write_block(const File &f, const std::string &path, Box3 global, int dof, Box3 lo, Box3 count,
                           const double *data);
PetscErrorCode read_block(const File &f, const std::string &path, Box3 global, int dof, Box3 lo, Box3 count,
                          double *data);

// ---- ragged per-row records (e.g. contact history): group/count int64[n_rows], group/offset int64[n_rows] (first
// record of each row), group/values double[total][width]. counts[i] records of `width` doubles belong to row
// row0 + i; values holds them flattened in row order. The offsets make any row range readable on any rank count.
// values_name names the values dataset (a checkpoint calls its contacts' springs "spring"); *first_record, when
// given, gets this rank's first record (for a dataset of the records written beside the values).
PetscErrorCode write_ragged(const File &f, const std::string &group, int64_t n_rows, int64_t row0, int64_t n,
                            const int64_t *counts, int width, const double *values,
                            const std::string &values_name = "values", int64_t *first_record = nullptr);
PetscErrorCode read_ragged(const File &f, const std::string &group, int64_t row0, int64_t n, int width,
                           std::vector<int64_t> *counts, std::vector<double> *values,
                           const std::string &values_name = "values");
// The first record of rows [row0, row0 + n) of a ragged group (the offset of row0; 0 when n == 0), for reading
// a dataset of the records kept beside the values.
PetscErrorCode ragged_first_record(const File &f, const std::string &group, int64_t row0, int64_t n, int64_t *first);

} // namespace fb::h5
