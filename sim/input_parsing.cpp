// The JSON and sample-object readers and the step assignment shared by the input sources
// (sim/input_parsing.hpp).
#include "sim/input_parsing.hpp"

#include <algorithm>
#include <cstdlib>
#include <limits>

#include "sim/error.hpp"
#include "sim/world.hpp"

namespace sim::input_detail {

namespace {

const char* const kPosInf = "~staplesim-number-overflow:+inf";
const char* const kNegInf = "~staplesim-number-overflow:-inf";

}  // namespace

// ---- JSON text with overflowing numbers ---------------------------------------------------------
// nlohmann refuses numbers beyond the double range (out_of_range.406). Replace every such number
// token (outside strings) by a marker string that the sample reader turns into +-infinity.
std::string tame_overflow(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  size_t i = 0;
  const size_t n = text.size();
  while (i < n) {
    const char c = text[i];
    if (c == '"') {  // copy a string literal with its escapes
      size_t j = i + 1;
      while (j < n && text[j] != '"') j += text[j] == '\\' ? 2 : 1;
      j = std::min(n, j + 1);
      out.append(text, i, j - i);
      i = j;
      continue;
    }
    if (c == '-' || (c >= '0' && c <= '9')) {
      size_t j = i + 1;
      while (j < n && (std::isdigit(static_cast<unsigned char>(text[j])) || text[j] == '.' || text[j] == 'e' ||
                       text[j] == 'E' || text[j] == '+' || text[j] == '-'))
        ++j;
      const std::string tok = text.substr(i, j - i);
      const double v = std::strtod(tok.c_str(), nullptr);
      if (std::isinf(v)) {
        out += '"';
        out += v > 0 ? kPosInf : kNegInf;
        out += '"';
      } else {
        out += tok;
      }
      i = j;
      continue;
    }
    out += c;
    ++i;
  }
  return out;
}

json parse_tolerant(const std::string& text, const std::string& file) {
  try {
    json j = json::parse(text);
    jr::require_unique_keys(text, file);
    return j;
  } catch (const json::out_of_range&) {
    return jr::parse(tame_overflow(text), file);
  } catch (const json::parse_error&) {
    return jr::parse(text, file);  // rethrows as InputError with line and column
  }
}

bool lenient_number(const json& j, double* v) {
  if (j.is_number()) {
    *v = j.get<double>();
    return true;
  }
  if (j.is_string()) {
    const std::string& s = j.get_ref<const std::string&>();
    if (s == kPosInf) { *v = std::numeric_limits<double>::infinity(); return true; }
    if (s == kNegInf) { *v = -std::numeric_limits<double>::infinity(); return true; }
  }
  return false;
}

// ---- Sample objects (dense lists and stream lines) ----------------------------------------------
bool read_sample(const json& j, HapticSample* s, Problem* pr) {
  if (!j.is_object()) {
    *pr = {"", "expected a sample object"};
    return false;
  }
  static const char* const kKeys[] = {"t_us", "tool", "position_mm", "orientation_wxyz", "jaw", "buttons"};
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find_if(std::begin(kKeys), std::end(kKeys), [&](const char* k) { return it.key() == k; }) ==
        std::end(kKeys)) {
      *pr = {"/" + it.key(), "unknown member (expected t_us, tool, position_mm, orientation_wxyz, jaw, buttons)"};
      return false;
    }
  auto need = [&](const char* k) -> const json* {
    auto it = j.find(k);
    if (it == j.end()) {
      *pr = {"", std::string("missing required member \"") + k + "\""};
      return nullptr;
    }
    return &*it;
  };
  const json* t = need("t_us");
  if (!t) return false;
  if (!t->is_number_integer() || (t->is_number_unsigned() && t->get<uint64_t>() > static_cast<uint64_t>(INT64_MAX))) {
    *pr = {"/t_us", "expected an integer number of microseconds"};
    return false;
  }
  s->device_time_us = t->get<int64_t>();
  if (s->device_time_us < 0) {
    *pr = {"/t_us", "expected a device time >= 0 (microseconds since the session start)"};
    return false;
  }
  const json* tool = need("tool");
  if (!tool) return false;
  if (!tool->is_string()) {
    *pr = {"/tool", "expected the tool name as a string"};
    return false;
  }
  s->tool = tool->get<std::string>();
  const json* p = need("position_mm");
  if (!p) return false;
  if (!p->is_array() || p->size() != 3) {
    *pr = {"/position_mm", "expected an array of 3 numbers"};
    return false;
  }
  for (int k = 0; k < 3; ++k)
    if (!lenient_number((*p)[k], &s->position_mm[k])) {
      *pr = {"/position_mm/" + std::to_string(k), "expected a number"};
      return false;
    }
  s->orientation = Quat{};
  if (auto it = j.find("orientation_wxyz"); it != j.end()) {
    if (!it->is_array() || it->size() != 4) {
      *pr = {"/orientation_wxyz", "expected a quaternion [w, x, y, z] of 4 numbers"};
      return false;
    }
    double q[4];
    for (int k = 0; k < 4; ++k)
      if (!lenient_number((*it)[k], &q[k])) {
        *pr = {"/orientation_wxyz/" + std::to_string(k), "expected a number"};
        return false;
      }
    s->orientation = {q[0], q[1], q[2], q[3]};
  }
  s->jaw = 1.0;
  if (auto it = j.find("jaw"); it != j.end() && !lenient_number(*it, &s->jaw)) {
    *pr = {"/jaw", "expected a number (0 closed .. 1 open)"};
    return false;
  }
  s->buttons = 0;
  if (auto it = j.find("buttons"); it != j.end()) {
    if (!it->is_number_integer() || it->get<int64_t>() < 0 || it->get<int64_t>() > UINT32_MAX) {
      *pr = {"/buttons", "expected an integer in [0, 4294967295] (button bits)"};
      return false;
    }
    s->buttons = static_cast<uint32_t>(it->get<int64_t>());
  }
  return true;
}

int64_t first_step_for(double dt, int64_t t) {
  if (t <= step_end_time_us(dt, 0)) return 0;
  const double dt_us = dt * 1e6;
  int64_t k = std::max<int64_t>(0, static_cast<int64_t>(static_cast<double>(t) / dt_us) - 2);
  while (step_end_time_us(dt, k) < t) ++k;
  while (k > 0 && step_end_time_us(dt, k - 1) >= t) --k;
  return k;
}

std::string Assigner::assign(int64_t t, int64_t not_before, int64_t* k) {
  if (t > max_t && t - max_t > kMaxLeadUs)
    return "device time " + std::to_string(t) + " us is more than " + std::to_string(kMaxLeadUs / 1000000) +
           " s after every earlier sample (" + std::to_string(max_t) + " us); device times start at the session start";
  *k = std::max({step, first_step_for(dt, t), not_before});
  step = *k;
  max_t = std::max(max_t, t);
  return "";
}

}  // namespace sim::input_detail
