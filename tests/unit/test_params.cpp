#include "fluidbed/core/params.hpp"
#include "test_util.hpp"
TEST(Params, Placeholder) { EXPECT_TRUE(true); }
