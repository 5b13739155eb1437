// The SQLite catalog shared by patina-server and patina-bake workers (DESIGN.md "Storage").
#pragma once

namespace patina::catalog {}
