// The session schema, embedded verbatim from schemas/session.sql (the single source of the format):
// CMake writes the file's text as a raw string literal to <build>/generated/record/session_schema.inc
// (from record/session_schema.inc.in) at configure time. Edit only schemas/session.sql.
#include "record/schema.hpp"

namespace record {

std::string_view session_schema_sql() {
  static constexpr std::string_view kSql =
#include "record/session_schema.inc"
      ;
  return kSql;
}

}  // namespace record
