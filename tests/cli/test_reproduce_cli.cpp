// `dcoupling reproduce --quick`: every file, real figures, and numbers that agree with the
// paper's claims.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#include <nlohmann/json.hpp>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

// One run shared by the tests below, and by their processes: ctest runs each test as its own
// process, and a reproduction takes seconds (half a minute under ASan). The first process
// to take the lock runs it; the others wait and reuse it while the binary is unchanged.
const fs::path& reproduced() {
  static const fs::path dir = [] {
    const fs::path root = fs::path(test_tmp_dir()) / "reproduce-shared";
    fs::create_directories(root.parent_path());
    const fs::path binary = test_program();
    const std::string stamp = std::to_string(fs::file_size(binary)) + " " +
                              std::to_string(fs::last_write_time(binary).time_since_epoch().count()) + "\n";
    const fs::path stamp_file = root.string() + ".stamp";
    const int lock = ::open((root.string() + ".lock").c_str(), O_CREAT | O_RDWR, 0644);
    EXPECT_GE(lock, 0) << "cannot open the lock file beside " << root;
    if (lock >= 0) ::flock(lock, LOCK_EX);
    if (!fs::exists(stamp_file) || read_file(stamp_file) != stamp) {
      fs::remove(stamp_file);
      fs::remove_all(root);
      const auto r = run_dcoupling({"reproduce", "--quick", "--out", root.string()});
      EXPECT_EQ(r.exit_code, 0) << r.err;
      if (r.exit_code == 0) write_file(stamp_file, stamp);
    }
    if (lock >= 0) ::close(lock);  // releases the lock
    return root;
  }();
  return dir;
}

nlohmann::json experiment(const std::string& id) {
  const auto report = nlohmann::json::parse(read_file(reproduced() / "report.json"));
  for (const auto& e : report["experiments"])
    if (e["id"] == id) return e;
  ADD_FAILURE() << "no experiment " << id;
  return {};
}

bool is_png(const std::string& bytes) {
  return bytes.size() > 1000 && bytes.substr(0, 8) == std::string("\x89PNG\r\n\x1a\n", 8);
}

}  // namespace

TEST(ReproduceCli, EveryFigureIsARealImageWithItsDataAndScript) {
  const auto report = nlohmann::json::parse(read_file(reproduced() / "report.json"));
  const std::string md = read_file(reproduced() / "report.md");
  ASSERT_GE(report["experiments"].size(), 4u);
  for (const auto& e : report["experiments"]) {
    SCOPED_TRACE(e["id"].get<std::string>());
    ASSERT_FALSE(e["figures"].empty());
    EXPECT_FALSE(e["parameters"].empty());
    for (const auto& f : e["figures"]) {
      const fs::path png = reproduced() / f["file"].get<std::string>();
      EXPECT_TRUE(is_png(read_file(png))) << png;
      fs::path svg = png, gp = png;
      svg.replace_extension(".svg");
      gp.replace_extension(".gp");
      const std::string svg_text = read_file(svg), script = read_file(gp);
      EXPECT_NE(svg_text.find("<svg"), std::string::npos) << svg;
      EXPECT_NE(svg_text.find("<path"), std::string::npos) << "no plotted series in " << svg;
      // Every data file the script plots exists beside it.
      for (std::size_t at = script.find(".csv'"); at != std::string::npos;
           at = script.find(".csv'", at + 1)) {
        const std::size_t open = script.rfind('\'', at);
        const std::string data = script.substr(open + 1, at + 4 - open - 1);
        EXPECT_TRUE(fs::exists(png.parent_path() / data)) << data;
      }
      EXPECT_NE(md.find("](" + f["file"].get<std::string>() + ")"), std::string::npos)
          << "report.md lacks " << f["file"];
    }
  }
  for (const auto& name : list_files(reproduced()))
    EXPECT_EQ(name.find(".partial"), std::string::npos) << name;
}

TEST(ReproduceCli, HomingNumbersAgreeWithThePaper) {
  const auto noise = experiment("1-homing-noise");
  EXPECT_TRUE(noise["agrees"]);
  EXPECT_LT(noise["numbers"]["eps_0"]["worst_final_distance"].get<double>(), 1e-6);
  EXPECT_LT(noise["numbers"]["eps_0"]["max_estimate_error"].get<double>(), 1e-9);
  EXPECT_GT(noise["numbers"]["eps_1"]["max_estimate_error"].get<double>(),
            0.1);  // noise visibly moves the estimate
  const auto spin = experiment("2-rotated-translated");
  EXPECT_TRUE(spin["agrees"]);
  EXPECT_EQ(spin["numbers"]["rotation_status"], "max_time");  // converged_below = 0: ran the whole time
  EXPECT_LT(spin["numbers"]["rotation_worst_final_distance"].get<double>(), 1e-6);
  EXPECT_LT(spin["numbers"]["translation_worst_error"].get<double>(), 1e-6);
  const auto unstable = experiment("3-instability");
  EXPECT_EQ(unstable["numbers"]["status"], "diverged");
  EXPECT_EQ(unstable["numbers"]["predicted_stable"], false);
  const auto steady = experiment("7-steady-state-error");
  EXPECT_TRUE(steady["agrees"]);
  EXPECT_NEAR(steady["numbers"]["gaussian_over_uniform_at_2.5"].get<double>(), std::sqrt(3.0), 0.35);
  // Beyond the paper: sampled data; the boundary is T |alpha| = 2 sin(pi / (2 (2 d + 1))), alpha = -5.
  const auto sampled = experiment("8-sampled-data-region");
  EXPECT_TRUE(sampled["agrees"]) << sampled["finding"];
  EXPECT_NEAR(sampled["numbers"]["boundary"][0]["largest_stable_period"].get<double>(), 0.4, 1e-6);
  EXPECT_NEAR(sampled["numbers"]["boundary"][1]["largest_stable_period"].get<double>(), 0.2, 1e-6);
  EXPECT_GT(read_file(reproduced() / "8-sampled-data-region" / "sampled_region.csv").size(), 100u);
  // Beyond the paper: a formation change; both laws reach the second shape, W jumps at the switch.
  const auto change = experiment("11-formation-change");
  EXPECT_TRUE(change["agrees"]) << change["finding"];
  for (const char* law : {"distance_coupled", "gradient"}) {
    EXPECT_EQ(change["numbers"][law]["shape_in_force"], 1) << law;
    EXPECT_GT(change["numbers"][law]["W_after_switch"].get<double>(), 1.0) << law;
    EXPECT_LT(change["numbers"][law]["W_before_switch"].get<double>(), 0.1) << law;
    EXPECT_LT(change["numbers"][law]["final_W"].get<double>(), 1e-3) << law;
  }
  EXPECT_EQ(read_file(reproduced() / "11-formation-change" / "metrics_gradient.csv").rfind("t,W\n", 0), 0u);
  EXPECT_EQ(read_file(reproduced() / "11-formation-change" / "trajectory_distance_coupled.csv")
                .rfind("t,agent,x,y", 0),
            0u);
}

namespace {
// The header line of a CSV file of the reproduction, and its number of data rows.
std::pair<std::string, int> csv_shape(const fs::path& file) {
  const std::string text = read_file(file);
  const std::size_t eol = text.find('\n');
  return {text.substr(0, eol), static_cast<int>(std::count(text.begin(), text.end(), '\n')) - 1};
}
}  // namespace

TEST(ReproduceCli, UnicycleFormationFormsFromRandomHeadings) {
  // Beyond the paper: field experiment (2).
  const auto e = experiment("9-unicycle-formation");
  EXPECT_TRUE(e["agrees"]) << e["finding"];
  const int seeds = e["numbers"]["seeds"].get<int>();
  EXPECT_GE(seeds, 5);
  const auto& near = e["numbers"]["starts"]["near"];
  EXPECT_EQ(near["distance-coupled"]["converged"].get<int>(), seeds);
  EXPECT_GT(near["distance-coupled"]["median_time_to_threshold"].get<double>(),
            0.5);  // the robots had to turn and drive
  EXPECT_LE(e["numbers"]["shown"]["distance-coupled"]["final_W"].get<double>(), 1e-6);
  const fs::path dir = reproduced() / "9-unicycle-formation";
  const auto [seeds_header, seed_rows] = csv_shape(dir / "seeds.csv");
  EXPECT_EQ(seeds_header,
            "start,seed,dc_status,dc_time,dc_final_W,dc_mirror_W,gradient_status,gradient_time,"
            "gradient_final_W,gradient_mirror_W");
  EXPECT_EQ(seed_rows, 2 * seeds);  // near and arena starts
  for (const std::string law : {"distance_coupled", "gradient"}) {
    EXPECT_EQ(csv_shape(dir / ("trajectory_" + law + ".csv")).first, "t,agent,x,y,heading");
    EXPECT_EQ(csv_shape(dir / ("metrics_" + law + ".csv")).first, "t,W");
    EXPECT_GT(csv_shape(dir / ("metrics_" + law + ".csv")).second, 10);
    // Every robot's starting heading is drawn.
    const std::string gp = read_file(dir / ("paths_" + law + ".gp"));
    EXPECT_NE(gp.find("$headings using 1:2:3:4 with vectors"), std::string::npos);
  }
}

TEST(ReproduceCli, RangeFaultsDegradeBothLawsAndTheReportSaysByHowMuch) {
  // Beyond the paper: field experiment (3).
  const auto e = experiment("10-formation-range-faults");
  EXPECT_TRUE(e["agrees"]) << e["finding"];
  const int seeds = e["numbers"]["seeds"].get<int>();
  for (const std::string law : {"distance-coupled", "gradient"}) {
    SCOPED_TRACE(law);
    const auto& n = e["numbers"]["laws"][law];
    // Exact ranges reach rounding; noise leaves a floor; outliers and dropouts raise it.
    EXPECT_LT(n["noise-free"]["median_tail_mean_W"].get<double>(), 1e-9);
    const double noise = n["noise"]["median_tail_mean_W"].get<double>(),
                 faults = n["faults"]["median_tail_mean_W"].get<double>();
    EXPECT_GT(noise, 1e-3);
    EXPECT_GT(faults, 2 * noise);
    EXPECT_DOUBLE_EQ(n["faults_over_noise"].get<double>(), faults / noise);
    EXPECT_EQ(n["faults"]["diverged"].get<int>(), 0);
  }
  EXPECT_NE(e["finding"].get<std::string>().find("law degrades less"), std::string::npos);
  const fs::path dir = reproduced() / "10-formation-range-faults";
  const auto [header, rows] = csv_shape(dir / "seeds.csv");
  EXPECT_EQ(header, "seed,law,ranges,status,initial_W,final_W,tail_mean_W");
  EXPECT_EQ(rows, seeds * 2 * 3);  // two laws, three range conditions
  for (const std::string law : {"distance_coupled", "gradient"})
    for (const std::string ranges : {"noise-free", "noise", "faults"}) {
      const auto [metrics_header, samples] = csv_shape(dir / ("metrics_" + law + "_" + ranges + ".csv"));
      EXPECT_EQ(metrics_header, "t,W");
      EXPECT_EQ(samples, 601);  // 30 s every 0.05 s, both ends
    }
}

TEST(ReproduceCli, SameSeedGivesTheSameBytesWhateverTheThreadCount) {
  // The shared run used every core (experiments side by side); this one runs them one by one.
  TempDir other("reproduce");
  ASSERT_EQ(
      run_dcoupling({"reproduce", "--quick", "--threads", "1", "--out", other.path().string()}).exit_code, 0);
  int compared = 0;
  for (const auto& folder : list_files(reproduced())) {
    if (!fs::is_directory(reproduced() / folder)) continue;
    for (const auto& name : list_files(reproduced() / folder)) {
      const std::string ext = fs::path(name).extension().string();
      if (ext != ".csv" && ext != ".gp" && ext != ".svg") continue;
      EXPECT_EQ(read_file(other / folder / name), read_file(reproduced() / folder / name))
          << folder << "/" << name;
      ++compared;
    }
  }
  EXPECT_GE(compared, 40);  // 15 figures: their data, scripts and SVGs
  auto numbers = [](const fs::path& dir) {
    nlohmann::json report = nlohmann::json::parse(read_file(dir / "report.json"));
    report.erase("elapsed_seconds");
    return report.dump();
  };
  EXPECT_EQ(numbers(other.path()), numbers(reproduced()));
}

TEST(ReproduceCli, FormationNumbersAgreeWithThePaper) {
  const auto formation = experiment("4-formation");
  EXPECT_EQ(formation["numbers"]["shown_status"], "converged");
  EXPECT_LT(formation["numbers"]["shown_final_W"].get<double>(), 1e-6);
  EXPECT_GT(formation["numbers"]["trials"].get<int>(), 10);
  const auto groups = experiment("5-translated-groups");
  EXPECT_TRUE(groups["agrees"]);
  EXPECT_LT(groups["numbers"]["max_offset_error_any_step"].get<double>(), 1e-9);
  const auto roa = experiment("6-region-of-attraction");
  EXPECT_TRUE(roa["agrees"]);
  EXPECT_LT(roa["numbers"]["mean_diverged_fraction_cos_above_0.3"].get<double>(), 0.05);
  EXPECT_GT(roa["numbers"]["mean_diverged_fraction_cos_below_-0.3"].get<double>(), 0.5);
  EXPECT_EQ(roa["numbers"]["gradient_max_diverged_fraction"].get<double>(), 0.0);
  // The figure shades the exact band cos(theta) <= 0, not an interpolation between grid points.
  const std::string gp = read_file(reproduced() / "6-region-of-attraction" / "roa.gp");
  EXPECT_NE(gp.find("set object rectangle from 90, graph 0 to 270, graph 1"), std::string::npos) << gp;
  EXPECT_NE(gp.find("set object rectangle from -270, graph 0 to -90, graph 1"), std::string::npos) << gp;
  // Each law's own verdict beside the homing bound: the gradient law is stable at every angle.
  const std::string csv = read_file(reproduced() / "6-region-of-attraction" / "roa.csv");
  EXPECT_NE(csv.find(",predicted_stable,dc_prediction,gradient_prediction\n"), std::string::npos);
  EXPECT_EQ(csv.find("stable,unstable\n"), std::string::npos) << csv;  // gradient column never unstable
  EXPECT_NE(csv.find("\n180,"), std::string::npos);
  const auto report = nlohmann::json::parse(read_file(reproduced() / "report.json"));
  EXPECT_EQ(report["experiments"].size(), 12u);
  for (const auto& e : report["experiments"]) EXPECT_TRUE(e["agrees"]) << e["id"] << ": " << e["finding"];
}

TEST(ReproduceCli, ReportHtmlLinksEveryExperimentAndTheInteractivePagesItWrote) {
  const std::string html = read_file(reproduced() / "report.html");
  const auto report = nlohmann::json::parse(read_file(reproduced() / "report.json"));
  for (const auto& e : report["experiments"]) {
    const std::string id = e["id"];
    EXPECT_NE(html.find("<section id=\"" + id + "\">"), std::string::npos) << id;
    EXPECT_NE(html.find("href=\"#" + id + "\""), std::string::npos) << id;
  }
  // Every relative link points at a file that is there; the pages are the viewer's.
  std::size_t pages = 0, links = 0;
  for (std::size_t at = html.find("href=\""); at != std::string::npos; at = html.find("href=\"", at + 1)) {
    const std::string target = html.substr(at + 6, html.find('"', at + 6) - at - 6);
    if (target.empty() || target[0] == '#') continue;
    ++links;
    EXPECT_TRUE(fs::is_regular_file(reproduced() / target)) << target;
    if (target.size() > 5 && target.substr(target.size() - 5) == ".html") {
      ++pages;
      EXPECT_NE(read_file(reproduced() / target).find("id=\"dcv-meta\""), std::string::npos) << target;
    }
  }
  EXPECT_GT(links, pages);
  EXPECT_GE(pages, 6u) << "the sweep of 6, the runs of 3 and 4, the trajectory_<name>.csv of 1, 5, 9, 11";
  EXPECT_TRUE(fs::is_regular_file(reproduced() / "6-region-of-attraction" / "view.html"));
  EXPECT_TRUE(fs::is_regular_file(reproduced() / "1-homing-noise" / "view-eps0.html"));
}

TEST(ReproduceCli, AntipodalSwapsCollideWithoutTheFilterAndNeverWithIt) {
  // Beyond the paper: 8, 16 and 32 robots swapping to antipodal points (the barrier filter).
  const auto e = experiment("12-antipodal-swaps");
  EXPECT_TRUE(e["agrees"]) << e["finding"];
  const int trials = e["numbers"]["trials"].get<int>();
  ASSERT_GE(trials, 1);
  const double contact = 2 * e["numbers"]["radius"].get<double>();
  EXPECT_GT(e["numbers"]["margin_32"].get<double>(), 0.0) << "margin: auto from the declared noise";
  const fs::path dir = reproduced() / "12-antipodal-swaps";
  const auto rows = csv_rows(read_file(dir / "trials.csv"));
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0], (std::vector<std::string>{"robots", "condition", "trial", "margin", "collisions",
                                               "min_distance", "boundary_exits", "infeasible_steps",
                                               "active_fraction", "deadlocked", "arrived", "time_to_goal"}));
  ASSERT_EQ(rows.size(), 1u + 3u * 3u * static_cast<std::size_t>(trials));
  // The deadlock rate recomputed from the per-trial rows: trials with some robot deadlocked.
  std::map<std::string, int> deadlock_trials, seen;
  for (std::size_t i = 1; i < rows.size(); ++i) {
    const auto& row = rows[i];
    SCOPED_TRACE(row[0] + " robots, " + row[1] + ", trial " + row[2]);
    const int collisions = std::stoi(row[4]), deadlocked = std::stoi(row[9]), arrived = std::stoi(row[10]);
    const double closest = std::stod(row[5]);
    if (row[1] == "unfiltered") {
      if (row[0] == "32") EXPECT_GT(collisions, 0);
      if (collisions > 0) EXPECT_LT(closest, contact);
    } else {
      EXPECT_EQ(collisions, 0);
      EXPECT_GE(closest, contact);
      EXPECT_EQ(std::stoi(row[6]), 0) << "boundary exits";
    }
    EXPECT_GE(deadlocked, 0);
    EXPECT_LE(deadlocked, std::stoi(row[0]));
    EXPECT_LE(arrived, std::stoi(row[0]));
    deadlock_trials[row[0] + "/" + row[1]] += deadlocked > 0;
    ++seen[row[0] + "/" + row[1]];
  }
  EXPECT_EQ(seen.size(), 9u);
  const auto summary = csv_rows(read_file(dir / "swaps.csv"));
  ASSERT_EQ(summary.size(), 10u);
  for (const std::string robots : {"8", "16", "32"})
    for (const std::string condition : {"unfiltered", "filtered", "sidestep"}) {
      SCOPED_TRACE(robots + " " + condition);
      const double rate = e["numbers"]["robots"][robots][condition]["deadlock_rate"].get<double>();
      EXPECT_GE(rate, 0.0);
      EXPECT_LE(rate, 1.0);
      EXPECT_EQ(seen[robots + "/" + condition], trials);
      EXPECT_DOUBLE_EQ(rate, static_cast<double>(deadlock_trials[robots + "/" + condition]) / trials);
      EXPECT_EQ(e["numbers"]["robots"][robots][condition]["deadlock_trials"].get<int>(),
                deadlock_trials[robots + "/" + condition]);
      bool listed = false;
      for (const auto& row : summary)
        if (row[0] == robots && row[1] == condition) {
          listed = true;
          EXPECT_DOUBLE_EQ(std::stod(row[6]), rate);
        }
      EXPECT_TRUE(listed);
    }
  // Unfiltered, nothing stops the robots: no deadlock, and they all arrive.
  EXPECT_EQ(e["numbers"]["robots"]["32"]["unfiltered"]["deadlock_rate"].get<double>(), 0.0);
  EXPECT_EQ(e["numbers"]["robots"]["32"]["unfiltered"]["arrived_all"].get<int>(), trials);
  // The formation laws: the swap is the start rotated by pi, already an equilibrium.
  for (const char* law : {"distance-coupled", "gradient"}) {
    EXPECT_LT(e["numbers"]["formation"][law]["initial_W"].get<double>(), 1e-9) << law;
    EXPECT_LT(e["numbers"]["formation"][law]["max_displacement"].get<double>(), 1e-9) << law;
  }
  EXPECT_EQ(csv_shape(dir / "min_distance_32_filtered.csv").first, "t,min_distance");
}
