// trajectory.csv as `dcoupling run` streams it: every number reads back to the same double,
// bit for bit, in the fewest digits that do (checked against printf's shortest exact form),
// and the rows are those of the per-agent recorder (an independent formatting path).
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "dcoupling/scenario/formation_output.hpp"

using namespace dcoupling;

namespace {

std::vector<std::string> split(const std::string& text, char by) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  for (;;) {
    const std::size_t end = text.find(by, begin);
    out.push_back(text.substr(begin, end - begin));
    if (end == std::string::npos) return out;
    begin = end + 1;
  }
}

// Significant digits of a decimal text ("-0.00125e+3" -> 3).
int significant_digits(const std::string& field) {
  std::string mantissa = field.substr(0, field.find_first_of("eE"));
  mantissa.erase(std::remove(mantissa.begin(), mantissa.end(), '-'), mantissa.end());
  mantissa.erase(std::remove(mantissa.begin(), mantissa.end(), '.'), mantissa.end());
  const std::size_t first = mantissa.find_first_not_of('0');
  if (first == std::string::npos) return 1;
  const std::size_t last = mantissa.find_last_not_of('0');
  return static_cast<int>(last - first + 1);
}

// The shortest "%.*e" text of v that reads back as v (1 to 17 significant digits).
std::string least_scientific(double v) {
  char text[64];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(text, sizeof text, "%.*e", digits - 1, v);
    if (std::strtod(text, nullptr) == v) break;
  }
  return text;
}

// Values of every kind: log-uniform magnitudes over the whole range, both signs, and the
// edge cases (zeros, the extremes, subnormals, short decimals, 2^53 + 2).
double draw(std::mt19937_64& rng, std::size_t index) {
  static const double specials[] = {0.0,      -0.0,    1.0,      0.1,       1.0 / 3.0,          DBL_MAX,
                                    -DBL_MAX, DBL_MIN, 4.9e-324, -2.5e-320, 9007199254740994.0, 1e21,
                                    1e-7,     123456.5};
  if (index < sizeof specials / sizeof specials[0]) return specials[index];
  std::uniform_real_distribution<double> exponent(-300.0, 300.0), mantissa(1.0, 10.0);
  const double v = mantissa(rng) * std::pow(10.0, exponent(rng));
  return rng() & 1 ? -v : v;
}

}  // namespace

TEST(FormationCsvStream, EveryNumberRoundTripsInTheFewestDigits) {
  const int n = 3, m = 37, samples = 300;  // about 2 MB: the buffer is handed on several times
  std::mt19937_64 rng(27);
  std::ostringstream trajectory, metrics;
  scenario::FormationCsvRecorder recorder(n, true, {"vx", "vy", "vz"});
  std::vector<double> written;
  {
    scenario::FormationCsvStream stream(trajectory, metrics, n, true, {"vx", "vy", "vz"});
    std::size_t drawn = 0;
    for (int s = 0; s < samples; ++s) {
      Eigen::MatrixXd x(n, m), e(n, m), v(n, m);
      for (Eigen::MatrixXd* a : {&x, &e, &v})
        for (Eigen::Index k = 0; k < a->size(); ++k) (*a)(k) = draw(rng, drawn++);
      const double t = 0.05 * s, W = std::abs(draw(rng, drawn++));
      stream.on_state_columns(t, v);
      recorder.on_state_columns(t, v);
      stream.on_sample(t, x, &e, W);
      recorder.on_sample(t, x, &e, W);
      for (Eigen::Index k = 0; k < m; ++k) {
        for (const Eigen::MatrixXd* a : {&x, &e, &v})
          for (int i = 0; i < n; ++i) written.push_back((*a)(i, k));
      }
    }
  }
  const std::vector<std::string> lines = split(trajectory.str(), '\n');
  ASSERT_EQ(lines.size(),
            1u + static_cast<std::size_t>(m) * samples + 1);  // header, rows, "" after the last \n
  EXPECT_EQ(lines.front(), "t,agent,x,y,z,est_x,est_y,est_z,vx,vy,vz");
  EXPECT_EQ(lines.back(), "");
  std::size_t next = 0;
  for (std::size_t r = 1; r + 1 < lines.size(); ++r) {
    const std::vector<std::string> fields = split(lines[r], ',');
    ASSERT_EQ(fields.size(), 11u) << lines[r];
    EXPECT_EQ(fields[1], std::to_string((r - 1) % m));
    for (std::size_t f = 2; f < fields.size(); ++f, ++next) {
      const std::string& text = fields[f];
      double back = 0.0;
      const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), back);
      ASSERT_TRUE(ec == std::errc() && end == text.data() + text.size()) << text;
      ASSERT_EQ(std::memcmp(&back, &written[next], sizeof back), 0)
          << text << " reads back as " << back << ", written " << written[next];
      // The fewest digits that read back, found with printf (which rounds correctly): the
      // field has that many, or (a whole number in fixed notation) no more characters
      // than that scientific form.
      const std::string least = least_scientific(written[next]);
      if (text.find_first_of(".e") != std::string::npos)
        EXPECT_EQ(significant_digits(text), significant_digits(least)) << text << " vs " << least;
      else
        EXPECT_LE(text.size(), least.size()) << text << " vs " << least;
    }
  }
  EXPECT_EQ(next, written.size());
  // The same rows as the recorder's string formatting (it groups them by agent).
  std::vector<std::string> streamed(lines.begin() + 1, lines.end() - 1);
  std::vector<std::string> recorded = split(recorder.trajectory_csv(), '\n');
  EXPECT_EQ(recorded.front(), lines.front());
  recorded.erase(recorded.begin());
  recorded.pop_back();
  std::sort(streamed.begin(), streamed.end());
  std::sort(recorded.begin(), recorded.end());
  EXPECT_TRUE(streamed == recorded);
  EXPECT_EQ(metrics.str(), recorder.metrics_csv());
}

TEST(FormationCsvStream, ANonFiniteSampleIsNotWritten) {
  std::ostringstream trajectory, metrics;
  {
    scenario::FormationCsvStream stream(trajectory, metrics, 2, false);
    Eigen::MatrixXd x(2, 3);
    x << 1, 2, 3, 4, 5, 6;
    stream.on_sample(0.0, x, nullptr, 1.5);
    x(1, 2) = NAN;
    stream.on_sample(0.01, x, nullptr, 2.0);
  }
  EXPECT_EQ(trajectory.str(), "t,agent,x,y\n0,0,1,4\n0,1,2,5\n0,2,3,6\n");
  EXPECT_EQ(metrics.str(), "t,W\n0,1.5\n");
}
