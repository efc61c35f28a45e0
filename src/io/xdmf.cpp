// XDMF side files for a snapshot directory (see docs/output.md). They hold only light data (XML) that points
// at the datasets inside the snapshot files, so rewriting them at every snapshot costs a few kilobytes.
#include "fluidbed/io/snapshot.hpp"
#include "internal.hpp"

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace fb::io {

namespace detail {

namespace {
// The shortest text that reads back as the same double (0.025, not 0.025000000000000001).
std::string num(double v) {
  char b[40];
  for (int prec = 15; prec <= 17; ++prec) {
    std::snprintf(b, sizeof b, "%.*g", prec, v);
    if (std::strtod(b, nullptr) == v) break;
  }
  return b;
}

void header(std::string &s, const char *collection) {
  s += "<?xml version=\"1.0\" ?>\n<!DOCTYPE Xdmf SYSTEM \"Xdmf.dtd\" []>\n<Xdmf Version=\"3.0\">\n  <Domain>\n";
  s += std::string("    <Grid Name=\"") + collection + "\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
}

void footer(std::string &s) { s += "    </Grid>\n  </Domain>\n</Xdmf>\n"; }

std::string data_item(const std::string &dims, bool integer, const std::string &file, const std::string &dset) {
  return "<DataItem Dimensions=\"" + dims + "\" NumberType=\"" + (integer ? "Int" : "Float") +
         "\" Precision=\"8\" Format=\"HDF\">" + file + ":" + dset + "</DataItem>";
}

std::string stem(const std::string &file) {
  auto p = file.rfind('.');
  return p == std::string::npos ? file : file.substr(0, p);
}

} // namespace

std::string write_atomically(const std::string &path, const std::string &text) {
  std::string tmp = path + ".tmp";
  FILE *fp = std::fopen(tmp.c_str(), "w");
  if (!fp) return "cannot create '" + tmp + "': " + std::strerror(errno);
  size_t put = std::fwrite(text.data(), 1, text.size(), fp);
  int e = errno;
  int closed = std::fclose(fp);
  if (closed != 0 && put == text.size()) e = errno;
  if (put != text.size() || closed != 0) {
    std::remove(tmp.c_str());
    return "cannot write '" + tmp + "': " + std::strerror(e);
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return "cannot rename '" + tmp + "' to '" + path + "': " +
                                                           std::strerror(errno);
  return "";
}

std::string particles_xdmf(const std::vector<XdmfEntry> &entries) {
  std::string s;
  header(s, "particles");
  for (const auto &e : entries) {
    const std::string n = std::to_string(e.n_particles), n3 = n + " 3";
    s += "      <Grid Name=\"" + stem(e.file) + "\" GridType=\"Uniform\">\n";
    s += "        <Time Value=\"" + num(e.time) + "\"/>\n";
    // One vertex cell per particle; the id column (0..N-1 in row order) is exactly the connectivity, so
    // ParaView gets cells (Surface/Glyph representations work) without storing anything extra.
    s += "        <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" + n + "\" NodesPerElement=\"1\">\n          " +
         data_item(n, true, e.file, "/particles/id") + "\n        </Topology>\n";
    s += "        <Geometry GeometryType=\"XYZ\">\n          " + data_item(n3, false, e.file, "/particles/position") +
         "\n        </Geometry>\n";
    s += "        <Attribute Name=\"id\" AttributeType=\"Scalar\" Center=\"Node\">\n          " +
         data_item(n, true, e.file, "/particles/id") + "\n        </Attribute>\n";
    s += "        <Attribute Name=\"velocity\" AttributeType=\"Vector\" Center=\"Node\">\n          " +
         data_item(n3, false, e.file, "/particles/velocity") + "\n        </Attribute>\n";
    s += "        <Attribute Name=\"angular_velocity\" AttributeType=\"Vector\" Center=\"Node\">\n          " +
         data_item(n3, false, e.file, "/particles/angular_velocity") + "\n        </Attribute>\n";
    s += "      </Grid>\n";
  }
  footer(s);
  return s;
}

std::string gas_xdmf(const std::vector<XdmfEntry> &entries) {
  std::string s;
  header(s, "gas");
  for (const auto &e : entries) {
    if (!(e.porosity || e.pressure || e.velocity)) continue;
    const int nx = e.cells[0], ny = e.cells[1], nz = e.cells[2];
    // XDMF orders structured dimensions slowest first (z y x), for the origin and spacing too.
    const std::string cells = std::to_string(nz) + " " + std::to_string(ny) + " " + std::to_string(nx);
    const std::string nodes =
        std::to_string(nz + 1) + " " + std::to_string(ny + 1) + " " + std::to_string(nx + 1);
    double h[3];
    for (int d = 0; d < 3; ++d) h[d] = (e.hi[d] - e.lo[d]) / e.cells[d];
    s += "      <Grid Name=\"" + stem(e.file) + "\" GridType=\"Uniform\">\n";
    s += "        <Time Value=\"" + num(e.time) + "\"/>\n";
    s += "        <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" + nodes + "\"/>\n";
    s += "        <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n";
    s += "          <DataItem Name=\"Origin\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
         "Format=\"XML\">" +
         num(e.lo[2]) + " " + num(e.lo[1]) + " " + num(e.lo[0]) + "</DataItem>\n";
    s += "          <DataItem Name=\"Spacing\" Dimensions=\"3\" NumberType=\"Float\" Precision=\"8\" "
         "Format=\"XML\">" +
         num(h[2]) + " " + num(h[1]) + " " + num(h[0]) + "</DataItem>\n";
    s += "        </Geometry>\n";
    auto attr = [&](const char *name, bool vector) {
      s += std::string("        <Attribute Name=\"") + name + "\" AttributeType=\"" + (vector ? "Vector" : "Scalar") +
           "\" Center=\"Cell\">\n          " +
           data_item(vector ? cells + " 3" : cells, false, e.file, std::string("/gas/") + name) +
           "\n        </Attribute>\n";
    };
    if (e.porosity) attr("porosity", false);
    if (e.pressure) attr("pressure", false);
    if (e.velocity) attr("velocity", true);
    s += "      </Grid>\n";
  }
  footer(s);
  return s;
}

std::string write_xdmf(const std::string &dir, const std::vector<XdmfEntry> &entries) {
  std::string err = write_atomically(dir + "/particles.xmf", particles_xdmf(entries));
  if (!err.empty()) return err;
  bool any_gas = false;
  for (const auto &e : entries) any_gas = any_gas || e.porosity || e.pressure || e.velocity;
  if (any_gas) err = write_atomically(dir + "/gas.xmf", gas_xdmf(entries));
  return err;
}

} // namespace detail

PetscErrorCode write_xdmf_files(const std::string &dir, const std::vector<XdmfEntry> &entries) {
  PetscFunctionBeginUser;
  std::string err = detail::write_xdmf(dir, entries);
  PetscCheck(err.empty(), PETSC_COMM_SELF, PETSC_ERR_FILE_WRITE, "XDMF output in '%s': %s", dir.c_str(),
             err.c_str());
  PetscFunctionReturn(PETSC_SUCCESS);
}

} // namespace fb::io
