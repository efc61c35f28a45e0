// fluidbed-test: ranks=1 timeout=60 labels=architecture
// The layering of docs/architecture.md, checked on the #include lines by tools/layer-graph --check: no module
// includes one it may not (the script's KNOWN_BREAKS is empty), and no module reads another's case keys. And the
// check itself can fail: on a small tree of its own where the gas includes the DEM, the DEM the parallel layer, or
// the gas reads the DEM's key, it names the edge or the key and the file.
#include <filesystem>
#include <fstream>
#include <string>

#include "run_case.hpp"
#include "test_util.hpp"

namespace fs = std::filesystem;

TEST(Layers, NoIncludeCrossesAForbiddenEdge) {
  std::string out;
  EXPECT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, FLUIDBED_SOURCE_DIR), 0)
      << out;
}

TEST(Layers, TheCheckFindsANewBreak) {
  const std::string root = fb::testing::scratch_dir("layers");
  fs::remove_all(root + "/tree");
  for (const char *d : {"/tree/tools", "/tree/include/fluidbed/gas", "/tree/include/fluidbed/dem",
                        "/tree/include/fluidbed/parallel", "/tree/src/dem"})
    fs::create_directories(root + d);
  fs::copy_file(std::string(FLUIDBED_SOURCE_DIR) + "/tools/layer-graph", root + "/tree/tools/layer-graph");
  // allowed edges only: the check passes
  std::ofstream(root + "/tree/include/fluidbed/dem/dem_system.hpp") << "#include \"fluidbed/core/block_map.hpp\"\n";
  std::ofstream(root + "/tree/src/dem/dem_system.cpp") << "#include \"fluidbed/core/redistribute.hpp\"\n";
  std::string out;
  ASSERT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, root + "/tree"), 0) << out;
  // a new break: the gas reaching into the DEM
  std::ofstream(root + "/tree/include/fluidbed/gas/solver.hpp") << "#include \"fluidbed/dem/particles.hpp\"\n";
  EXPECT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, root + "/tree"), 1) << out;
  EXPECT_NE(out.find("gas -> dem breaks the layering"), std::string::npos) << out;
  EXPECT_NE(out.find("include/fluidbed/gas/solver.hpp"), std::string::npos) << out;
  // and one of the two breaks the build used to let through, now an error like any other
  fs::remove(root + "/tree/include/fluidbed/gas/solver.hpp");
  std::ofstream(root + "/tree/include/fluidbed/dem/dem_system.hpp") << "#include \"fluidbed/parallel/x.hpp\"\n";
  EXPECT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, root + "/tree"), 1) << out;
  EXPECT_NE(out.find("dem -> parallel breaks the layering"), std::string::npos) << out;
}

TEST(Layers, TheCheckFindsAModuleReadingAnotherModulesKey) {
  // "No module reads another's keys" (docs/architecture.md): a module reads the keys it declares, in its parameter
  // parser (*_params.cpp) only. A small tree of its own where that holds, then the two ways to break it.
  const std::string root = fb::testing::scratch_dir("layers_params");
  fs::remove_all(root + "/tree");
  for (const char *d : {"/tree/tools", "/tree/include/fluidbed/dem", "/tree/src/dem", "/tree/src/gas", "/tree/src/run"})
    fs::create_directories(root + d);
  fs::copy_file(std::string(FLUIDBED_SOURCE_DIR) + "/tools/layer-graph", root + "/tree/tools/layer-graph");
  std::ofstream(root + "/tree/include/fluidbed/dem/dem_system.hpp") << "#include \"fluidbed/core/block_map.hpp\"\n";
  std::ofstream(root + "/tree/src/dem/dem_system.cpp") << "#include \"fluidbed/core/redistribute.hpp\"\n";
  std::ofstream(root + "/tree/src/dem/dem_params.cpp")
      << "void DemParams::declare(Params &P) {\n  P.real(\"dem_diameter\", \"m\", \"Particle diameter\", 5e-4);\n}\n"
         "  p.diameter = P.get_real(\"dem_diameter\");\n";
  std::ofstream(root + "/tree/src/gas/gas_params.cpp")
      << "  P.real(\"gas_pressure\", \"Pa\", \"Operating pressure\", 1e5);\n"
         "  g.pressure = P.get_real(\"gas_pressure\");\n";
  // the run owns the loop: it may read any key and hand it on
  std::ofstream(root + "/tree/src/run/simulation.cpp") << "  const double d = P.get_real(\"dem_diameter\");\n";
  std::string out;
  ASSERT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, root + "/tree"), 0) << out;
  // the gas's parser reads the DEM's key
  std::ofstream(root + "/tree/src/gas/gas_params.cpp", std::ios::app) << "  g.d = P.get_real(\"dem_diameter\");\n";
  EXPECT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, root + "/tree"), 1) << out;
  EXPECT_NE(out.find("gas reads the key 'dem_diameter' of dem: src/gas/gas_params.cpp"), std::string::npos) << out;
  // a module's own key, but read outside its parser
  std::ofstream(root + "/tree/src/gas/gas_params.cpp") << "  P.real(\"gas_pressure\", \"Pa\", \"p\", 1e5);\n";
  std::ofstream(root + "/tree/src/gas/gas_solver.cpp") << "  p_op_ = P->get_real(\"gas_pressure\");\n";
  EXPECT_EQ(fb::testing::run_shell("/usr/bin/python3 tools/layer-graph --check", &out, root + "/tree"), 1) << out;
  EXPECT_NE(out.find("gas reads a case value (get_real(\"gas_pressure\")) outside a parameter parser: "
                     "src/gas/gas_solver.cpp"),
            std::string::npos)
      << out;
}
