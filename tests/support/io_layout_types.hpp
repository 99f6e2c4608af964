// The eight state layouts (DESIGN.md §2) as one googletest type list, for typed tests that must
// hold in every layout.
#pragma once

#include <gtest/gtest.h>

#include "plumb/core/layout.hpp"

namespace plumb::test {

using AllLayouts =
    ::testing::Types<core::LayoutOnline, core::LayoutFixG, core::LayoutFixBa, core::LayoutFixGBa,
                     core::LayoutOnlineNoExt, core::LayoutFixGNoExt, core::LayoutFixBaNoExt,
                     core::LayoutFixGBaNoExt>;

}  // namespace plumb::test
