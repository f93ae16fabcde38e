#pragma once
// What the report (report_page.cpp) takes from the view pages (html_view.cpp). Internal to src/plot.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "dcoupling/plot/html_view.hpp"

namespace dcoupling::plot::detail {

/// A JSON file, with a located error when it is not one.
nlohmann::json read_json_file(const std::filesystem::path& path);
std::string html_escape(const std::string& s);
/// The folder holds a sweep's roa.csv.
bool is_sweep_folder(const std::filesystem::path& folder);
/// The interactive page of a run in `folder` from its trajectory and metrics CSVs (file names).
std::string run_page_html(const std::filesystem::path& folder, const ViewOptions& options,
                          const std::string& trajectory, const std::string& metrics);
/// The interactive page of the sweep in `folder`.
std::string sweep_page_html(const std::filesystem::path& folder);

}  // namespace dcoupling::plot::detail
