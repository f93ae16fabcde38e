// The reproduction's report.html (write_report_pages): each experiment's claim, finding,
// interactive pages (view.html, view-<name>.html, written beside its CSVs), figures, parameters.
#include <algorithm>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/html_view.hpp"
#include "view_assets.hpp"  // generated from viewer/ (cmake/EmbedFiles.cmake)
#include "view_pages.hpp"

namespace dcoupling::plot {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace detail;

namespace {

// Interactive pages of one experiment's folder: its roa.csv, trajectory.csv, and each
// trajectory_<name>.csv (with metrics_<name>.csv), each as view.html or view-<name>.html beside
// them. Returns (link text, page written) for each.
std::vector<std::pair<std::string, fs::path>> write_experiment_views(const fs::path& dir,
                                                                     const ViewOptions& options) {
  std::vector<std::pair<std::string, fs::path>> views;
  if (!fs::is_directory(dir)) return views;
  if (is_sweep_folder(dir)) {
    io::write_file_atomically(dir / "view.html", sweep_page_html(dir));
    views.emplace_back("region of attraction", dir / "view.html");
  }
  std::vector<std::string> trajectories;
  for (const auto& entry : fs::directory_iterator(dir)) {
    const std::string file = entry.path().filename().string();
    if (entry.is_regular_file() && file.rfind("trajectory", 0) == 0 && entry.path().extension() == ".csv")
      trajectories.push_back(file);
  }
  std::sort(trajectories.begin(), trajectories.end());
  for (const auto& file : trajectories) {
    const std::string name = fs::path(file).stem().string().substr(10);  // "", "_eps0", ...
    const fs::path page = dir / (name.empty() ? "view.html" : "view-" + name.substr(1) + ".html");
    if (name.empty() && is_sweep_folder(dir)) continue;  // view.html is the sweep's
    io::write_file_atomically(page, run_page_html(dir, options, file, "metrics" + name + ".csv"));
    views.emplace_back(name.empty() ? "run" : name.substr(1), page);
  }
  return views;
}

// One experiment's section of the report: the claim, the finding, its interactive pages, its
// figures and parameters. `link` makes a path relative to the report; `pages` gets the pages written.
template <class Link>
void write_experiment_section(std::ostream& body, const json& e, const fs::path& folder,
                              const ViewOptions& options, const Link& link, std::vector<fs::path>& pages) {
  const std::string id = e.value("id", "");
  body << "<section id=\"" << html_escape(id) << "\"><h2>" << html_escape(id) << ": "
       << html_escape(e.value("title", "")) << "</h2>\n<p><b>Paper's claim.</b> "
       << html_escape(e.value("claim", "")) << "</p>\n<p><b>This run "
       << (e.value("agrees", false) ? "agrees" : "does not agree") << ".</b> "
       << html_escape(e.value("finding", "")) << "</p>\n";
  const auto views = id.empty() ? std::vector<std::pair<std::string, fs::path>>{}
                                : write_experiment_views(folder / id, options);
  for (const auto& view : views) pages.push_back(view.second);
  if (!views.empty()) {
    body << "<p class=\"views\">Interactive: ";
    for (const auto& [label, page] : views)
      body << "<a href=\"" << link(page) << "\">" << html_escape(label) << "</a> ";
    body << "</p>\n";
  }
  if (e.contains("figures"))
    for (const auto& f : e["figures"]) {
      const std::string file = f.value("file", ""), caption = f.value("caption", "");
      if (f.value("drawn", true) && !file.empty())
        body << "<figure><a href=\"" << link(folder / file) << "\"><img loading=\"lazy\" src=\""
             << link(folder / file) << "\" alt=\"" << html_escape(caption) << "\"></a><figcaption>"
             << html_escape(caption) << "</figcaption></figure>\n";
      else
        body << "<p class=\"missing\">Figure not drawn: " << html_escape(caption) << "</p>\n";
    }
  if (e.contains("parameters") && !e["parameters"].empty()) {
    body << "<details><summary>Parameters</summary><ul>\n";
    for (const auto& p : e["parameters"]) body << "<li>" << html_escape(p.get<std::string>()) << "</li>\n";
    body << "</ul></details>\n";
  }
  body << "</section>\n";
}

}  // namespace

std::vector<fs::path> write_report_pages(const fs::path& folder, const fs::path& report_path,
                                         const ViewOptions& options) {
  const fs::path report_json = folder / "report.json";
  const json report = read_json_file(report_json);
  const fs::path out = report_path.empty() ? folder / "report.html" : report_path;
  // Links are relative to the report, so the folder can be moved or served as it is.
  const fs::path base = out.parent_path().empty() ? fs::path(".") : out.parent_path();
  const auto link = [&](const fs::path& target) {
    return html_escape(fs::proximate(target, base).generic_string());
  };
  std::ostringstream body;
  const auto& experiments = report.contains("experiments") ? report["experiments"] : json::array();
  int agreeing = 0;
  for (const auto& e : experiments) agreeing += e.value("agrees", false);
  body << "<h1>Reproduction of the paper's experiments</h1>\n<p>" << html_escape(report.value("paper", ""))
       << ". Seed " << report.value("seed", 0) << (report.value("quick", false) ? ", quick run" : "") << ": "
       << agreeing << " of " << experiments.size()
       << " experiments agree with the paper's claims.</p>\n<ul class=\"toc\">\n";
  for (const auto& e : experiments) {
    const std::string id = e.value("id", "");
    body << "<li><a href=\"#" << html_escape(id) << "\">" << html_escape(id)
         << "</a>: " << html_escape(e.value("title", "")) << " <span class=\""
         << (e.value("agrees", false) ? "ok" : "bad") << "\">"
         << (e.value("agrees", false) ? "agrees" : "does not agree") << "</span></li>\n";
  }
  body << "</ul>\n";
  std::vector<fs::path> pages{out};
  for (const auto& e : experiments) write_experiment_section(body, e, folder, options, link, pages);
  std::string html(view_assets::report_html);
  const auto put = [&html](std::string_view marker, const std::string& with) {
    const std::size_t at = html.find(marker);
    if (at == std::string::npos) throw std::logic_error("report template without " + std::string(marker));
    html.replace(at, marker.size(), with);
  };
  put("/*DCV_CSS*/", std::string(view_assets::report_css));
  put("<!--DCV_BODY-->", body.str());
  io::write_file_atomically(out, html);
  return pages;
}

fs::path write_report_html(const fs::path& folder, const fs::path& report_path, const ViewOptions& options) {
  return write_report_pages(folder, report_path, options).front();
}

}  // namespace dcoupling::plot
