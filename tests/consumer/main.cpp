// Estimates a point from exact distances with the installed library; exit 0 when exact.
#include <dcoupling/estimation/distance_coupled_estimator.hpp>
#include <dcoupling/io/yaml_reader.hpp>
#include <iostream>

int main() {
  Eigen::MatrixXd anchors(2, 3);
  anchors << -5, 5, 0, -5, -5, 5;
  const dcoupling::DistanceCoupledEstimator estimator(anchors);
  const Eigen::Vector2d x(1.5, -2.0);
  const Eigen::VectorXd d = (anchors.colwise() - x).colwise().norm().transpose();
  const Eigen::VectorXd estimate = estimator.estimate(d);
  const auto doc = dcoupling::io::load_yaml_text("a: 1\n");
  std::cout << "estimate " << estimate.transpose() << " yaml a=" << doc.at("a").as_number() << "\n";
  return (estimate - x).norm() < 1e-12 && doc.at("a").as_number() == 1.0 ? 0 : 1;
}
