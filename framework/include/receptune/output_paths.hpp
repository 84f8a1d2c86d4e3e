#pragma once
// Names that end up in file paths (a problem's or a suite's name in a default output folder) and
// the output folders themselves: a hostile name never leaves the working directory, and a folder
// that cannot be written is refused before any work is done.
#include <filesystem>
#include <string>

namespace receptune {

/// True when `name` can be one path component as it is: non-empty, at most 128 bytes of
/// letters, digits, '-', '_', '.', '+', '=', not starting with '.' (no "..", no hidden file).
bool is_path_safe_name(const std::string& name);
/// `name` made into one safe path component: every other byte becomes '_', a leading '.' too;
/// empty -> "unnamed"; cut to 128 bytes. Identity on names is_path_safe_name() accepts.
std::string path_safe_name(const std::string& name);
/// Creates `dir` (and its parents) and writes and removes a probe file in it; throws Error with
/// one line naming the folder and the reason when either fails.
void require_writable_folder(const std::filesystem::path& dir);
/// Writes `text` to the file `path` (replacing it); throws Error "cannot write 'PATH'" when the
/// file cannot be opened or written.
void write_text_file(const std::filesystem::path& path, const std::string& text);

}  // namespace receptune
