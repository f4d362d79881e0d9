// handeye's LWPR model file: versioned, little-endian whatever the host, with
// a CRC-32 of the contents, written atomically (never torn). A file that is
// truncated, corrupted, of another format or of a newer version is refused
// with a message naming the file and what is wrong; the caller's model is
// untouched.
//
//   "HEYELWPR" | u32 version | u64 payload size | payload | u32 CRC-32(payload)
//
// The payload: dimensions, parameters, names (u32 length + bytes each),
// samples, then per output its receptive fields, all fields in full.
//
// Thread contract: any non-RT thread; save() reads the model, so not while
// another thread updates it.
#pragma once

#include <memory>
#include <string>

#include "lwpr_model.hpp"

namespace handeye::lwpr {

/// Version 2 added the input and output names.
inline constexpr std::uint32_t kFileVersion = 2;

/// The model as file bytes.
std::string serialize(const Model& m);
/// A model from file bytes; on error returns null and sets `error` (`name`
/// stands for the file in it).
std::unique_ptr<Model> deserialize(const std::string& bytes, const std::string& name,
                                   std::string& error);

/// Writes `path` atomically. Empty on success, else the reason.
std::string save(const Model& m, const std::string& path);
/// Reads `path`; null and `error` on failure.
std::unique_ptr<Model> load(const std::string& path, std::string& error);

}  // namespace handeye::lwpr
