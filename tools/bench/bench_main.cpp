// handeye-bench: measurements of the parts of handeye, printed as JSON for
// comparison with reference tools run in the same script.
#include "bench.hpp"

int main(int argc, char** argv) {
  CLI::App app(
      "handeye-bench: measurements of the parts of handeye (with --json, one JSON line each).",
      "handeye-bench");
  handeye::tools::configure(app);
  app.require_subcommand(1);
  handeye::bench::Run chosen;
  for (auto add :
       {handeye::bench::add_executive, handeye::bench::add_sim, handeye::bench::add_learner,
        handeye::bench::add_vision, handeye::bench::add_dds, handeye::bench::add_behaviours,
        handeye::bench::add_servo, handeye::bench::add_camera, handeye::bench::add_reachability})
    add(app, chosen);
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  return chosen();
}
