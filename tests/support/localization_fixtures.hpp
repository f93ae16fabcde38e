#pragma once
// Anchor layouts the localization tests share.
#include <Eigen/Core>

namespace dcoupling::testing {

/// 8 anchors around a 7 x 6 m room (2-D): corners and mid-sides, the room centred on the origin.
inline Eigen::MatrixXd square_room() {
  Eigen::MatrixXd a(2, 8);
  a << -3.5, 0.0, 3.5, 3.5, 3.5, 0.0, -3.5, -3.5,  //
      3.0, 3.0, 3.0, 0.0, -3.0, -3.0, -3.0, 0.0;
  return a;
}

}  // namespace dcoupling::testing
