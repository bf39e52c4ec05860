// BVH files: reading with errors that name the line, and writing that keeps the layout.
#pragma once
#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "silk/clip.hpp"

namespace silk {

/// Limits on what a file may make the reader allocate, each checked before allocating for it.
/// Every real file in the project's data lies far below them (at most 31 joints, and 41,822
/// poses: 1,901 frames of 22 joints).
struct BvhReadOptions {
  std::size_t max_bytes = std::size_t(512) << 20;  // larger files are refused before reading
  int max_joints = 1024;
  /// Frames × joints, as Frames: claims them: each pose takes 56 bytes, and a joint without
  /// channels takes no text on a motion line, so the text's size alone does not bound them.
  /// 2^24 poses are 940 MB (an hour at 120 fps of 38 joints).
  std::size_t max_poses = std::size_t(1) << 24;
};

/// A channel's name as BVH writes it: "Xposition" ... "Zrotation".
const char* channel_name(const Channel& channel);
/// A joint's channel names in file order, separated by spaces ("" for none).
std::string channel_names(const Joint& joint);

/// Parses BVH text. `source_name` names the input in error messages ("walk.bvh:12: ...").
/// Accepts any rotation order, 3 or 6 channels on any joint, End Sites, tabs or spaces, CRLF,
/// exponents and trailing blank lines. Throws silk::Error naming the line and what was
/// expected for: a truncated header, an unknown channel, a non-numeric value, a motion line
/// with the wrong number of values, a Frames: count above the motion lines (lines beyond it
/// are frames too, as Blender reads them: some exporters count one short), a
/// frame time that is not positive, duplicate joint names, too many joints, a non-finite
/// value, more poses (Frames: × joints) than options.max_poses, and text longer than
/// options.max_bytes.
Clip parse_bvh(std::string_view text, const std::string& source_name,
               const BvhReadOptions& options = {});

/// Reads and parses a file; the size limit is checked before the file is read.
Clip read_bvh_file(const std::string& path, const BvhReadOptions& options = {});

/// A BVH file's text, refused (before reading) when larger than options.max_bytes.
std::string read_bvh_text(const std::string& path, const BvhReadOptions& options = {});

/// BVH text of the clip with its own hierarchy and channel layout, values printed with 6
/// decimals, so read -> write -> read gives the same numbers to that precision.
std::string write_bvh(const Clip& clip);

/// Writes to `path` through a temporary file in the same folder and a rename, so an error
/// never leaves a half-written file. Refuses to replace an existing file unless `overwrite`.
void write_bvh_file(const Clip& clip, const std::string& path, bool overwrite = false);

/// The BVH text `source` (that `clip` was read from) with the motion lines of the frames
/// where `rewrite` is true printed as write_bvh prints them; every other byte of the source,
/// header and untouched frame lines included, is kept as it was.
std::string write_bvh_over(std::string_view source, const Clip& clip, const std::vector<bool>& rewrite);

/// Writes `text` to `path` as write_bvh_file does: a temporary file beside it and a rename,
/// never replacing an existing file unless `overwrite`.
void write_file_atomically(const std::string& path, std::string_view text, bool overwrite = false);

}  // namespace silk
