// Import of the reference LWPR library's XML model files (lwpr_write_xml),
// so that users of that library can bring their models. The file keeps six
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

}  // namespace handeye::lwpr
