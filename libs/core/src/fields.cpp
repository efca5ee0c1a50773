#include "tn/core/fields.hpp"

#include <sstream>

namespace tn::fields {

namespace detail {
std::string join(const std::string& prefix, std::string_view key) {
  if (prefix.empty()) return std::string(key);
  if (key.empty()) return prefix;
  return prefix + "." + std::string(key);
}

std::string number_text(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string choices_text(const std::vector<std::string>& allowed) {
  std::string s;
  for (const auto& a : allowed) s += (s.empty() ? "" : ", ") + a;
  return s.empty() ? std::string() : std::string("one of: ").append(s);
}

std::vector<std::string> to_vector(std::initializer_list<std::string_view> allowed) {
  std::vector<std::string> v;
  for (auto a : allowed) v.emplace_back(a);
  return v;
}

std::string unit_suffix(std::string_view unit) {
  std::string s;
  if (!unit.empty()) s.append(" ").append(unit);  // (not " " + std::string: GCC 12's -Wrestrict false positive)
  return s;
}
}  // namespace detail

// ------------------------------------------------------------------ Loader

void Loader::operator()(std::string_view key, std::int64_t& v, Range r, std::string_view unit, std::string_view) {
  if (!status_.ok() || !node_.has(key)) return;
  double d = static_cast<double>(v);
  status_ = node_.get(key, d, r, unit);
  if (!status_.ok()) return;
  if (d != std::floor(d) || std::fabs(d) > 9e15) {
    status_ =
        InvalidArgument(node_.where(key), ": ", detail::join(node_.prefix(), key), " = ", d, " must be an integer");
    return;
  }
  v = static_cast<std::int64_t>(d);
}

// ------------------------------------------------------------------ Checker

void Checker::outside(std::string_view key, const std::string& value, const Range& r, std::string_view unit) {
  status_ = InvalidArgument(detail::join(prefix_, key), " = ", value, " is outside ", r.to_string(),
                            detail::unit_suffix(unit));
}

void Checker::operator()(std::string_view key, const std::string& v, std::initializer_list<std::string_view> allowed,
                         std::string_view) {
  if (!status_.ok() || allowed.size() == 0) return;
  for (auto a : allowed)
    if (v == a) return;
  status_ = InvalidArgument(detail::join(prefix_, key), " = ", v, " is not ",
                            detail::choices_text(detail::to_vector(allowed)));
}

void Checker::operator()(std::string_view key, const std::vector<double>& v, Range r, std::string_view unit,
                         std::size_t max_count, std::string_view) {
  if (!status_.ok()) return;
  if (v.size() > max_count) {
    status_ = InvalidArgument(detail::join(prefix_, key), " has ", v.size(), " entries, at most ", max_count);
    return;
  }
  for (std::size_t i = 0; i < v.size() && status_.ok(); ++i)
    if (!(std::isfinite(v[i]) && r.contains(v[i])))
      outside(std::string(key) + "[" + std::to_string(i) + "]", detail::number_text(v[i]), r, unit);
}

void Checker::operator()(std::string_view key, const Eigen::Vector3d& v, Range r, std::string_view unit,
                         std::string_view) {
  if (!status_.ok()) return;
  for (int i = 0; i < 3; ++i)
    if (!(std::isfinite(v[i]) && r.contains(v[i]))) {
      status_ = InvalidArgument(detail::join(prefix_, key), " = ", v, " is outside ", r.to_string(),
                                detail::unit_suffix(unit));
      return;
    }
}

// ------------------------------------------------------------------ Documenter

namespace {
std::string bounds_text(const Range& r) {
  const Range any = Range::Any();
  if (r.lo == any.lo && r.hi == any.hi) return "";
  return r.to_string();
}
}  // namespace

void Documenter::operator()(std::string_view key, double v, Range r, std::string_view unit, std::string_view text) {
  rows_.push_back(Row{detail::join(prefix_, key), "number", std::string(unit), detail::number_text(v), bounds_text(r),
                      std::string(text)});
}

void Documenter::operator()(std::string_view key, int v, Range r, std::string_view unit, std::string_view text) {
  rows_.push_back(Row{detail::join(prefix_, key), "integer", std::string(unit), std::to_string(v), bounds_text(r),
                      std::string(text)});
}

void Documenter::operator()(std::string_view key, std::int64_t v, Range r, std::string_view unit,
                            std::string_view text) {
  rows_.push_back(Row{detail::join(prefix_, key), "integer", std::string(unit), std::to_string(v), bounds_text(r),
                      std::string(text)});
}

void Documenter::operator()(std::string_view key, bool v, std::string_view text) {
  rows_.push_back(Row{detail::join(prefix_, key), "bool", "", v ? "true" : "false", "", std::string(text)});
}

void Documenter::operator()(std::string_view key, const std::string& v, std::initializer_list<std::string_view> allowed,
                            std::string_view text) {
  rows_.push_back(Row{detail::join(prefix_, key), "string", "", v, detail::choices_text(detail::to_vector(allowed)),
                      std::string(text)});
}

void Documenter::operator()(std::string_view key, const std::vector<double>& v, Range r, std::string_view unit,
                            std::size_t max_count, std::string_view text) {
  std::string value = "[";
  for (std::size_t i = 0; i < v.size(); ++i) value += (i ? ", " : "") + detail::number_text(v[i]);
  value += "]";
  const std::string b = bounds_text(r);
  rows_.push_back(Row{detail::join(prefix_, key), "list of numbers", std::string(unit), value,
                      str(b.empty() ? "" : "each in " + b + ", ", "at most ", max_count), std::string(text)});
}

void Documenter::operator()(std::string_view key, const Eigen::Vector3d& v, Range r, std::string_view unit,
                            std::string_view text) {
  const std::string b = bounds_text(r);
  rows_.push_back(
      Row{detail::join(prefix_, key), "[x, y, z]", std::string(unit),
          str("[", detail::number_text(v.x()), ", ", detail::number_text(v.y()), ", ", detail::number_text(v.z()), "]"),
          b.empty() ? "" : "each in " + b, std::string(text)});
}

std::string to_markdown(const std::vector<Row>& rows) {
  auto cell = [](const std::string& s) {
    std::string o;
    for (char c : s) o += c == '|' ? std::string("\\|") : std::string(1, c);
    return o;
  };
  std::string out = "| key | unit | default | bounds | what |\n|---|---|---|---|---|\n";
  for (const Row& r : rows)
    out += "| `" + r.key + "` | " + cell(r.unit) + " | " + cell(r.value) + " | " + cell(r.bounds) + " | " +
           cell(r.text) + " |\n";
  return out;
}

}  // namespace tn::fields
