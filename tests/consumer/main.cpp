// Estimates a point from exact distances with the installed library (with io, formats a
// number; with scenario, reads a YAML text); exit 0 when exact and the generated version
// header matches the package's.
#include <dcoupling/estimation/distance_coupled_estimator.hpp>
#include <dcoupling/version.hpp>
#include <iostream>
#include <string_view>
#ifdef CONSUMER_WITH_IO
#include <dcoupling/io/number_format.hpp>
#endif
#ifdef CONSUMER_WITH_SCENARIO
#include <dcoupling/scenario/yaml_reader.hpp>
#endif

int main() {
  Eigen::MatrixXd anchors(2, 3);
  anchors << -5, 5, 0, -5, -5, 5;
  const dcoupling::DistanceCoupledEstimator estimator(anchors);
  const Eigen::Vector2d x(1.5, -2.0);
  const Eigen::VectorXd d = (anchors.colwise() - x).colwise().norm().transpose();
  const Eigen::VectorXd estimate = estimator.estimate(d);
  bool ok = (estimate - x).norm() < 1e-12;
  std::cout << "dcoupling " << dcoupling::version_string << " estimate " << estimate.transpose();
  ok = ok && std::string_view(dcoupling::version_string) == EXPECTED_VERSION;
#ifdef CONSUMER_WITH_IO
  std::cout << " io 0.1=" << dcoupling::io::format_number(0.1);
  ok = ok && dcoupling::io::format_number(0.1) == "0.1";
#endif
#ifdef CONSUMER_WITH_SCENARIO
  const auto doc = dcoupling::scenario::load_yaml_text("a: 1\n");
  std::cout << " yaml a=" << doc.at("a").as_number();
  ok = ok && doc.at("a").as_number() == 1.0;
#endif
  std::cout << "\n";
  return ok ? 0 : 1;
}
