// Version files under DATA (version_files.h).
#include "version_files.h"

#include <chrono>
#include <system_error>

namespace patina::catalog {

namespace fs = std::filesystem;

std::string versionFilePath(std::int64_t model_id, int number, const fs::path& staged) {
  std::string out = "models/";
  out.append(std::to_string(model_id)).append("/").append(std::to_string(number));
  std::error_code ec;
  if (!fs::is_directory(staged, ec)) out.append(".sqlite");
  return out;
}

protocol::Status placeVersionFile(const fs::path& data_dir, const fs::path& staged_file, const std::string& relative) {
  fs::path final_path = data_dir / relative;
  std::error_code ec;
  fs::create_directories(final_path.parent_path(), ec);
  fs::rename(staged_file, final_path, ec);
  if (ec) {
    return protocol::ioError("catalog: cannot move " + staged_file.string() + " to " + final_path.string() + ": " +
                             ec.message());
  }
  return protocol::Status::ok();
}

protocol::StatusOr<std::optional<int>> inPlaceVersionNumber(const fs::path& data_dir, std::int64_t model_id,
                                                            int next_number, const fs::path& staged_file) {
  // The publisher owns n (it created those keys); n is past the last version, or another
  // publisher took it since (then it must try again). Numbers an unswept orphan holds are skipped.
  const fs::path model_folder = (data_dir / "models" / std::to_string(model_id)).lexically_normal();
  const fs::path staged = staged_file.lexically_normal();
  if (staged.parent_path() != model_folder) return std::optional<int>();
  const std::string name = staged.filename().string();
  const int claimed = !name.empty() && name.size() < 10 && name.find_first_not_of("0123456789") == std::string::npos
                          ? std::stoi(name)
                          : 0;
  if (claimed < next_number) {
    return protocol::failedPrecondition("catalog: version " + std::to_string(next_number) +
                                        " is the next version of model " + std::to_string(model_id) + ", not " + name);
  }
  return std::optional<int>(claimed);
}

void unplaceVersionFile(const fs::path& data_dir, const std::string& relative, const fs::path& staged_file) {
  std::error_code ec;
  fs::rename(data_dir / relative, staged_file, ec);
}

protocol::StatusOr<int> sweepVersionFiles(const fs::path& data_dir,
                                          const std::function<protocol::StatusOr<bool>(const std::string&)>& named,
                                          const std::function<protocol::StatusOr<bool>(std::int64_t)>& live,
                                          std::int64_t grace_ms) {
  int removed = 0;
  std::error_code ec;
  for (const auto& model_dir : fs::directory_iterator(data_dir / "models", ec)) {
    if (!model_dir.is_directory(ec)) continue;
    std::string model = model_dir.path().filename().string();
    for (const auto& entry : fs::directory_iterator(model_dir.path(), ec)) {
      std::string relative = "models/";
      relative.append(model).append("/").append(entry.path().filename().string());
      PATINA_ASSIGN_OR_RETURN(bool owned, named(relative));
      if (owned) continue;
      // A version being published writes its files before its row: young entries are left alone.
      std::error_code time_ec;
      const auto written = fs::last_write_time(entry.path(), time_ec);
      if (!time_ec && grace_ms > 0 &&
          fs::file_time_type::clock::now() - written < std::chrono::milliseconds(grace_ms)) {
        continue;
      }
      std::error_code rm;
      fs::remove_all(entry.path(), rm);
      if (!rm) ++removed;
    }
  }
  for (const auto& entry : fs::directory_iterator(data_dir / "staging", ec)) {
    std::string name = entry.path().filename().string();
    bool keep = false;
    if (name.starts_with("job") && name.size() > 3 && name.find_first_not_of("0123456789", 3) == std::string::npos &&
        name.size() < 19) {
      PATINA_ASSIGN_OR_RETURN(keep, live(static_cast<std::int64_t>(std::stoll(name.substr(3)))));
    }
    if (!keep) {
      std::error_code rm;
      fs::remove_all(entry.path(), rm);
      if (!rm) ++removed;
    }
  }
  return removed;
}

}  // namespace patina::catalog
