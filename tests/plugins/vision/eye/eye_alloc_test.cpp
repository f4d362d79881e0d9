// The eye's per-frame pipeline allocates nothing after the first frame.
#include <gtest/gtest.h>

#include "eye.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_paths.hpp"
#include "world.hpp"

namespace handeye::vision {
namespace {

TEST(EyeAllocation, NoneAfterTheFirstFrame) {
  sim::World w;
  std::string error;
  ASSERT_TRUE(sim::load_world(test::source_dir() + "/etc/worlds/default.yaml", w, error)) << error;
  sim::SimConfig c = sim::default_config();
  sim::Renderer renderer(c.stereo, c.arm, w, c.render);
  StereoFrame frame;
  renderer.allocate(frame);
  sim::SceneState s;
  s.pan = s.measured_pan = 0.15;
  s.tilt = s.measured_tilt = 0.85;
  renderer.render(s, frame);
  EyeParams p;
  SalienceParams blue;
  blue.target = Channel::blue;
  p.colours = {SalienceParams{}, blue};
  Eye eye(c.stereo, p);
  PerceptSet out;
  eye.process(frame, out);
  ASSERT_GE(out.count, 1);
  test::track_this_thread(true);
  test::reset_alloc_count();
  test::arm_alloc_counter(true);
  for (int k = 0; k < 20; ++k) eye.process(frame, out);
  test::arm_alloc_counter(false);
  test::track_this_thread(false);
  EXPECT_EQ(test::alloc_count(), 0);
  EXPECT_GE(out.count, 1);
}

}  // namespace
}  // namespace handeye::vision
