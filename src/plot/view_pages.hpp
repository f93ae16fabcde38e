#pragma once
// What src/plot's page writers share: the report (report_page.cpp) takes the view pages
// (html_view.cpp), both take page_encoding.cpp's helpers. Internal to src/plot.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dcoupling/plot/html_view.hpp"

namespace dcoupling::plot::detail {

// ---- page_encoding.cpp ----

/// A JSON file, with a located error when it is not one.
nlohmann::json read_json_file(const std::filesystem::path& path);
std::string html_escape(const std::string& s);
/// Little-endian bytes as base64 (the page decodes float32 / float64 blocks).
std::string base64(const void* data, std::size_t size);
std::string base64_floats(const std::vector<float>& values);
std::string base64_doubles(const std::vector<double>& values);
/// JSON inside <script type="application/json">: no '<' may start a closing tag.
std::string script_json(const nlohmann::json& value);

// ---- html_view.cpp ----

/// The folder holds a sweep's roa.csv.
bool is_sweep_folder(const std::filesystem::path& folder);
/// The interactive page of a run in `folder` from its trajectory and metrics CSVs (file names).
std::string run_page_html(const std::filesystem::path& folder, const ViewOptions& options,
                          const std::string& trajectory, const std::string& metrics);
/// The interactive page of the sweep in `folder`.
std::string sweep_page_html(const std::filesystem::path& folder);

}  // namespace dcoupling::plot::detail
