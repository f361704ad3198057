#pragma once
// Bailando's kinetic features and FID_k (lisiyao21/Bailando utils/features/kinetic.py,
// utils/metrics_new.py), on windows of one clip instead of whole dance sequences: per joint the
// average horizontal kinetic energy, vertical kinetic energy and energy expenditure, from world
// positions in metres with y up, a sliding window of 2 frames and the motion's own frame time.
// As written upstream, the expenditure's first velocity divides only p[t-1] by the frame time
// (an operator-precedence slip), so it depends on where the joint is: positions are taken
// relative to the root joint's position at the window's first frame, as Bailando subtracts the
// first frame's root before extracting.
#include <Eigen/Core>
#include <vector>

#include "eval/track.hpp"

namespace casg::eval {

// [3 * joints.size()] for frames [first, end) (joint-major: horizontal, vertical, expenditure).
// `to_metres` scales the track's units (0.01 for a BVH in cm).
std::vector<double> kinetic_features(const Track& track, const std::vector<int>& joints, int first,
                                     int end, double to_metres);

// One row of kinetic features per window of `window` frames every `stride` frames, windows
// starting at 0, stride, ... while they fit.
Eigen::MatrixXd kinetic_windows(const Track& track, const std::vector<int>& joints, int window,
                                int stride, double to_metres);

// Bailando's normalize(gt, pred): both sets standardised with the reference set's mean and
// population std (+1e-10).
void normalize_by_reference(Eigen::MatrixXd& reference, Eigen::MatrixXd& generated);

// Bailando's calculate_avg_distance: the mean L2 distance over all pairs of rows.
double mean_pairwise_distance(const Eigen::MatrixXd& features);

}  // namespace casg::eval
