// patina-bake: offline bakes and the worker loop. All logic lives in patina_bake_lib.
#include "cli.h"

int main(int argc, char** argv) { return patina::bake::runCli(argc, argv); }
