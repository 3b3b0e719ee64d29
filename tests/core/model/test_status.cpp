// Tests of core/model/status.cpp and frame_status.cpp: stable codes (they are file columns),
// names, ok() and the messages.
#include <somato/core/model/frame_status.h>
#include <somato/core/model/status.h>

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace somato {
namespace status_test {

TEST(Status, CodesAreStableAndNamed) {
  // The integer values are the status columns of metrics.sto and the IK summary.
  const std::pair<StatusCode, const char*> codes[] = {
      {StatusCode::Ok, "ok"},
      {StatusCode::Infeasible, "infeasible"},
      {StatusCode::IterationLimit, "iteration-limit"},
      {StatusCode::InvalidInput, "invalid-input"},
      {StatusCode::NumericalFailure, "numerical-failure"},
      {StatusCode::Unsupported, "unsupported"},
      {StatusCode::InverseDynamicsFailed, "inverse-dynamics-failed"},
      {StatusCode::NotConverged, "not-converged"},
      {StatusCode::Underdetermined, "underdetermined"},
      {StatusCode::NoData, "no-data"},
      {StatusCode::IntegrationFailed, "integration-failed"},
  };
  std::set<std::string> names;
  for (int i = 0; i < static_cast<int>(std::size(codes)); ++i) {
    EXPECT_EQ(static_cast<int>(codes[i].first), i);
    EXPECT_STREQ(toString(codes[i].first), codes[i].second);
    names.insert(codes[i].second);
  }
  EXPECT_EQ(names.size(), std::size(codes));
  EXPECT_STREQ(toString(static_cast<StatusCode>(99)), "unknown");
}

TEST(Status, OkNeedsCodeAndNoMessage) {
  Status s;
  EXPECT_TRUE(s.ok());
  EXPECT_EQ(s.str(), "ok");
  s.message = "acceptable level only";
  EXPECT_FALSE(s.ok());  // a warning: code Ok, but something to say
  EXPECT_EQ(s.str(), "ok: acceptable level only");
  s = Status{StatusCode::NotConverged, ""};
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.str(), "not-converged");
}

TEST(FrameStatus, NamesTheFrame) {
  FrameStatus st;
  st.frame = 12;
  st.time_s = 0.125;
  EXPECT_TRUE(st.ok());
  st.message = "virtual links: vl_x did not converge";
  EXPECT_FALSE(st.ok());
  EXPECT_EQ(st.code, StatusCode::Ok);
  EXPECT_EQ(st.str(), "frame 12 (time 0.125 s): virtual links: vl_x did not converge");
  st.code = StatusCode::InverseDynamicsFailed;
  EXPECT_EQ(static_cast<int>(st.code), 6);
}

}  // namespace status_test
}  // namespace somato
