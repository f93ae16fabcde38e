#pragma once
/// The interactive viewer (`dcoupling view`, reproduce's report.html): one self-contained HTML
/// file per output folder, its page (viewer/: JavaScript, CSS, HTML of this project) carried by
/// the program and the folder's data inlined as base64 float32, so it opens from file:// with
/// nothing fetched. Reads only what `run`, `sweep` and `reproduce` write.
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace dcoupling::plot {

/// What a folder holds, as the viewer sees it.
enum class ViewKind {
  run,        ///< trajectory.csv + summary.json (`dcoupling run`, homing or formation)
  sweep,      ///< roa.csv (`dcoupling sweep`, reproduce's region-of-attraction study)
  reproduce,  ///< report.json (`dcoupling reproduce`)
};

/// The kind of `folder`; throws io::InputError naming the files looked for when it is none.
ViewKind view_kind(const std::filesystem::path& folder);

struct ViewOptions {
  /// Numbers of recorded data the page keeps (positions, estimates, headings and V or W over
  /// all agents and kept frames): 4e6 are about 11 MB of base64 (states as 16-bit codes on each
  /// agent's own range, V or W as float32). Frames are thinned evenly in recorded-step index to
  /// fit (the first and last always kept); the page interpolates between them while playing.
  std::size_t value_budget = 4'000'000;
};

/// The page for a run or sweep folder. Throws io::InputError (file, line, column) on a CSV or
/// JSON it cannot read.
std::string view_html(const std::filesystem::path& folder, const ViewOptions& options = {});

/// reproduce's report.html for `folder` (report.json and the experiments' folders): every
/// experiment with its claim, finding and figures, linking the pages written beside its data
/// (`<experiment>/view.html` for its roa.csv or trajectory.csv, `view-<name>.html` for each
/// trajectory_<name>.csv with its metrics_<name>.csv). Writes those pages and the report
/// atomically; returns the report's path.
std::filesystem::path write_report_html(const std::filesystem::path& folder,
                                        const std::filesystem::path& report_path = {},
                                        const ViewOptions& options = {});
/// write_report_html, returning every page it wrote: the report first, then the experiments'
/// pages (reproduce writes them in its staging folder and adds them to the commit).
std::vector<std::filesystem::path> write_report_pages(const std::filesystem::path& folder,
                                                      const std::filesystem::path& report_path = {},
                                                      const ViewOptions& options = {});

/// Writes the page for `folder` to `out` atomically (default: folder/view.html; for a
/// reproduce folder, write_report_html). Returns the path written.
std::filesystem::path write_view(const std::filesystem::path& folder, const std::filesystem::path& out = {},
                                 const ViewOptions& options = {});

}  // namespace dcoupling::plot
