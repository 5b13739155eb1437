// Tiny option parsing shared by the patina-bake subcommands: "--name value" pairs and flags.
#pragma once

#include <map>
#include <optional>
#include <set>
#include <string>

#include "cli.h"

namespace patina::bake {

struct ParsedArgs {
  std::map<std::string, std::string> values;  // --name value
  std::set<std::string> flags;                // --flag
  std::string error;                          // non-empty: a usage error to print
};

// `with_value` lists the options that take a value, `flag_names` those that do not.
inline ParsedArgs parseArgs(const Args& args, const std::set<std::string>& with_value,
                            const std::set<std::string>& flag_names) {
  ParsedArgs out;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (with_value.count(a)) {
      if (i + 1 >= args.size()) {
        out.error = "option " + a + " needs a value";
        return out;
      }
      out.values[a] = args[++i];
    } else if (flag_names.count(a)) {
      out.flags.insert(a);
    } else {
      out.error = "unknown option '" + a + "'";
      return out;
    }
  }
  return out;
}

}  // namespace patina::bake
