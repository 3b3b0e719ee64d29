// Random but valid models for property tests and benchmarks.
#pragma once

#include <somato/core/model/model.h>

#include <random>

namespace somato::test {

struct RandomModelSpec {
  int bodies = 8;
  int virtual_links = 3;
  int wires = 20;
  int cartilages = 4;
  int max_points = 5;                  ///< points per wire: 2 .. max_points
  bool all_joint_types = true;         ///< free, ball, pin, weld; otherwise ball only
  double chain_bias = 0;               ///< probability that body i hangs on body i-1 (deep chains)
  std::vector<JointType> joint_types;  ///< if not empty: the joint type of each body
};

/// A model of the reference human's size (docs/method.md Table 1): 53 links, 28 virtual links,
/// 513 wires and 34 cartilages with 2..4 points, a deep-ish tree. For benchmarks.
RandomModelSpec humanSizedSpec();

/// A tree of bodies with random joint frames, inertias and joint types, virtual links, and
/// wires with via-points on random bodies (>= 2 distinct) -- a valid model.
Model makeRandomModel(const RandomModelSpec& spec, unsigned seed);

/// A random rotation vector with angle up to max_angle_rad.
Vec3 randomRotationVector(std::mt19937& rng, double max_angle_rad);

}  // namespace somato::test
