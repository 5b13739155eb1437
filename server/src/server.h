// patina-server: HTTP/WebSocket API v1 (DESIGN.md "HTTP API v1") over the catalog.
#pragma once

namespace patina::server {

// Runs the server's command line (serve, token create); returns the process exit code.
int runServerCli(int argc, char** argv);

}  // namespace patina::server
