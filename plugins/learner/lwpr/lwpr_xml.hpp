// The reference LWPR library's XML model files (lwpr_write_xml), read and
// written, so that users of that library can bring their models and take
// them back. The file keeps six
// significant decimals, so an imported model predicts like the original only
// to about that precision.
//
// Thread contract: any non-RT thread.
#pragma once

#include <memory>
#include <string>

#include "lwpr_model.hpp"

namespace handeye::lwpr {

/// Parses XML text; null and `error` ("name:line: what") on failure.
std::unique_ptr<Model> parse_reference_xml(const std::string& text, const std::string& name,
                                           std::string& error);
std::unique_ptr<Model> load_reference_xml(const std::string& path, std::string& error);

/// The model in the reference's XML format (what its lwpr_write_xml
/// writes): six decimals, so a model read back predicts like this one only
/// to about that precision. `name` is the LWPR element's name attribute.
std::string to_reference_xml(const Model& m, const std::string& name);
/// Writes it to `path` atomically. Empty on success, else the reason.
std::string save_reference_xml(const Model& m, const std::string& path, const std::string& name);

}  // namespace handeye::lwpr
