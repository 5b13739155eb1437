// protocol/openapi.yaml and the server's route table describe the same routes.
#include <gtest/gtest.h>

#include <fstream>
#include <regex>
#include <set>

#include "server.h"

TEST(OpenApi, documentsExactlyTheRegisteredRoutes) {
  std::ifstream in(std::string(PATINA_SOURCE_DIR) + "/protocol/openapi.yaml");
  ASSERT_TRUE(in) << "protocol/openapi.yaml is missing";
  std::set<std::pair<std::string, std::string>> documented;
  std::string line, path;
  bool in_paths = false;
  const std::regex path_line(R"(^  (/[^:\s]*):\s*$)");
  const std::regex method_line(R"(^    (get|put|post|delete|patch|head|options):\s*$)");
  while (std::getline(in, line)) {
    if (line == "paths:") {
      in_paths = true;
      continue;
    }
    if (!in_paths) continue;
    if (!line.empty() && line[0] != ' ') break;  // the next top-level key
    std::smatch m;
    if (std::regex_match(line, m, path_line)) {
      path = m[1];
    } else if (std::regex_match(line, m, method_line)) {
      std::string method = m[1];
      for (auto& c : method) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      documented.insert({method, path});
    }
  }
  std::set<std::pair<std::string, std::string>> registered;
  for (const auto& r : patina::server::registeredRoutes()) registered.insert(r);
  ASSERT_FALSE(registered.empty());
  for (const auto& r : registered)
    EXPECT_TRUE(documented.count(r)) << r.first << " " << r.second << " is not in openapi.yaml";
  for (const auto& d : documented)
    EXPECT_TRUE(registered.count(d)) << d.first << " " << d.second << " is documented but not served";
}
