// patina-server: serves the API, the web client and baked models. Logic lives in patina_server_lib.
#include "server.h"

int main(int argc, char** argv) { return patina::server::runServerCli(argc, argv); }
