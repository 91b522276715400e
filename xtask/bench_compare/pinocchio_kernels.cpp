// Times Pinocchio's kernels on a URDF, the same kernels and states as flexarm's criterion
// benchmarks (crates/flexarm-dynamics/benches/kernels.rs): built and run by `cargo xtask
// bench-compare` against the Pinocchio of the `pin` wheel (PyPI) in a venv under target/.
// Output: one line per kernel, "<kernel> <median ns>" over repeated timed batches.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

using namespace pinocchio;

template <class F>
double median_ns(F f) {
  const int batch = 2000, batches = 41;
  std::vector<double> t;
  for (int i = 0; i < 200; ++i) f();  // warm up
  for (int b = 0; b < batches; ++b) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < batch; ++i) f();
    auto t1 = std::chrono::steady_clock::now();
    t.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / batch);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s URDF TIP_LINK\n", argv[0]);
    return 2;
  }
  Model model;
  pinocchio::urdf::buildModel(std::string(argv[1]), model);
  Data data(model);
  const auto tip = model.getFrameId(argv[2]);
  const int nv = model.nv;
  // flexarm's benchmark states: x_i = sin((i + 1) 0.37 + seed), seeds 0.1 (q), 0.7 (v), 1.3 (a), 2.1 (tau) over its coordinates.
  Eigen::VectorXd q(nv), v(nv), a(nv), tau(nv);
  for (int i = 0; i < nv; ++i) {
    q[i] = std::sin((i + 1) * 0.37 + 0.1);
    v[i] = std::sin((i + 1) * 0.37 + 0.7);
    a[i] = std::sin((i + 1) * 0.37 + 1.3);
    tau[i] = std::sin((i + 1) * 0.37 + 2.1);
  }
  Data::Matrix6x J(6, nv);
  volatile double sink = 0;
  std::printf("fk_end_point %.1f\n", median_ns([&] { framesForwardKinematics(model, data, q); sink = data.oMf[tip].translation()[0]; }));
  std::printf("jacobian %.1f\n", median_ns([&] { J.setZero(); computeFrameJacobian(model, data, q, tip, LOCAL_WORLD_ALIGNED, J); sink = J(0, 0); }));
  std::printf("rnea %.1f\n", median_ns([&] { sink = rnea(model, data, q, v, a)[0]; }));
  std::printf("crba %.1f\n", median_ns([&] { sink = crba(model, data, q, Convention::WORLD)(0, 0); }));
  std::printf("bias %.1f\n", median_ns([&] { sink = nonLinearEffects(model, data, q, v)[0]; }));
  std::printf("forward_dynamics %.1f\n", median_ns([&] { sink = aba(model, data, q, v, tau, Convention::WORLD)[0]; }));
  return 0;
}
