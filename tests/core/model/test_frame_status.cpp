// Tests of core/frame_status.cpp: codes follow DistributionStatus, the message names the frame.
#include <somato/core/model/frame_status.h>

#include <gtest/gtest.h>

namespace somato {
namespace frame_status_test {

TEST(FrameStatus, CodesAndMessages) {
  for (DistributionStatus s :
       {DistributionStatus::Solved, DistributionStatus::Infeasible,
        DistributionStatus::IterationLimit, DistributionStatus::InvalidInput,
        DistributionStatus::NumericalFailure, DistributionStatus::Unsupported}) {
    EXPECT_EQ(static_cast<int>(frameCode(s)), static_cast<int>(s));
    EXPECT_STREQ(toString(frameCode(s)), toString(s));
  }
  EXPECT_EQ(static_cast<int>(FrameCode::InverseDynamicsFailed), 6);
  EXPECT_STREQ(toString(FrameCode::InverseDynamicsFailed), "inverse-dynamics-failed");
  FrameStatus st{12, 0.125, FrameCode::Solved, ""};
  EXPECT_TRUE(st.ok());
  st.message = "virtual links: vl_x did not converge";
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.str(), "frame 12 (time 0.125 s): virtual links: vl_x did not converge");
}

}  // namespace frame_status_test
}  // namespace somato
