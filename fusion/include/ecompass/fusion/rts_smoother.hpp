// Offline Rauch-Tung-Striebel smoother for the method's linear KF (HeadingKalmanFilter).
//
// A causal filter that removes the accelerometer's 1-16 Hz linear-acceleration error must lag the
// motion (fusion/README.md: at BROAD's ~98 deg/s RMS turn rate every 10 ms of lag costs ~1 deg of
// heading). A recording processed after the fact can use the future samples as well: the RTS
// backward pass combines each filtered state with the smoothed state of the next epoch, giving the
// estimate conditioned on the whole recording, with no lag. For post-processing only: the live
// component and the default of `ecompass fuse` stay causal.
//
// Use: record the filtered state before every prediction of the forward pass, then smooth once.
//   HeadingRtsSmoother s(filter.params());
//   // for each predict(dt) of the filter:
//   s.add_prediction(filter.state() /*before predict*/, dt);
//   std::vector<State> smoothed = s.take_smoothed(filter.state());   // final filtered state
// Epoch k is the state after k predictions and the updates that followed them (epoch 0: the state
// after initialisation and before the first prediction); smoothed[k] is its smoothed counterpart,
// so smoothed.size() == predictions() + 1.
//
// Backward pass per axis (the three axes of the KF are independent 2-state filters), with filtered
// x_f, P_f at epoch k, predicted x_p, P_p at k+1 and the transition F between them
// (Rauch, Tung, Striebel 1965; as in Saerkkae, "Bayesian Filtering and Smoothing", 2013, sec. 8.2):
//   C = P_f F^T P_p^-1,  x_s(k) = x_f + C (x_s(k+1) - x_p),  P_s(k) = P_f + C (P_s(k+1) - P_p) C^T.
// The predicted x_p, P_p are not stored: the backward pass recomputes them with the filter's own
// HeadingKalmanFilter::predict(dt) from the stored filtered state, which gives bit for bit the
// forward pass's prediction (wrap and pitch clamp included) at half the memory (the page faults
// of a second copy cost more than the recomputation: 186 s at 286 Hz is 53 k predictions).
// Heading and roll live on a circle: x_s(k+1) - x_p is wrapped into (-pi, pi] and x_s(k) back into
// the filter's range, exactly as the forward pass wraps its innovations and estimates
// (HeadingKalmanFilter::angle_difference / normalized_angle), so a turn through 0/360 does not
// jump. Pitch is clamped to +-90 deg as in the forward pass. Several predictions between two
// updates are fine (each is a step of the backward pass).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "ecompass/fusion/heading_kalman_filter.hpp"

namespace ecompass::fusion {

class HeadingRtsSmoother {
 public:
  using State = HeadingKalmanFilter::State;

  // `params`: those of the forward filter (its predict() is rerun in the backward pass).
  explicit HeadingRtsSmoother(const HeadingKalmanFilterParams& params = {}) : filter_(params) {}

  // One prediction of the forward pass: the filtered state just before predict(dt) (after all
  // updates since the previous prediction) and its interval dt (s).
  void add_prediction(const State& filtered, double dt);

  // Backward pass. `final_filtered` is the filter's state at the end of the forward pass.
  // Returns predictions() + 1 smoothed states (epoch k at index k), smoothed in place in the
  // recorded storage, which is handed over: the smoother is empty afterwards. Empty if
  // final_filtered is not initialized.
  std::vector<State> take_smoothed(const State& final_filtered);

  std::size_t predictions() const { return filtered_.size(); }
  void clear();
  void reserve(std::size_t predictions);

 private:
  HeadingKalmanFilter filter_;   // used for its predict() only
  std::vector<State> filtered_;  // epoch k before prediction k
  std::vector<double> dt_;       // interval of prediction k (s)
};

}  // namespace ecompass::fusion
