// The catalog (DESIGN.md "Storage"): see catalog.h.
#include "patina/catalog/catalog.h"
