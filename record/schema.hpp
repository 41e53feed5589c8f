// Identification of the session file format (schemas/session.sql is the single source; these
// constants are checked against it by tests/record/schema_test.cpp).
#pragma once
#include <cstdint>
#include <string_view>

namespace record {

inline constexpr int32_t kApplicationId = 0x5354504C;  // 'STPL' (PRAGMA application_id)
inline constexpr int32_t kFormatVersion = 3;           // PRAGMA user_version this build writes and reads
inline constexpr std::string_view kFormatName = "staplesim-session";  // meta.format

// The text of schemas/session.sql, embedded at build time.
std::string_view session_schema_sql();

}  // namespace record
