#include "server.h"

#include <iostream>

namespace patina::server {

int runServerCli(int /*argc*/, char** /*argv*/) {
  std::cerr << "patina-server: the HTTP server is being built (issue 4)\n";
  return 64;
}

}  // namespace patina::server
