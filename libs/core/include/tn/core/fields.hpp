#pragma once
// One field list per options struct, from which loading, validation and documentation are all
// derived, so each key, unit, bound and description is written once (the idea of Drake's
// `Serialize(Archive*)`). An options struct lists its fields in a member template:
//
//   struct SearchOptions {
//     int lrs_max_expansions = 200000;
//     template <typename Fields>
//     void fields(Fields& f) {
//       f("lrs_max_expansions", lrs_max_expansions, Range::Closed(1, 2e9), "", "LRS expansion budget");
//       f.group("sub", sub);                      // a nested options struct with its own fields()
//       f.list("attempts", attempts, 1, 8, "the solver ladder");   // a list of such structs
//     }
//     Status load(const ConfigNode& n) { return tn::fields::load(*this, n); }   // absent keys: defaults
//     Status validate() const { return tn::fields::check(*this, "search"); }    // every bound
//   };
//   tn::fields::document(SearchOptions{}, "search")   // rows: key, unit, default, bounds, text
//
// Field kinds: double, int and int64 (a Range and a unit), bool, std::string (allowed values, empty:
// any), an enum by name (`f.choice(key, v, {{"a", E::kA}, ...}, text)`),
// std::vector<double> (each element in the Range, at most `max_count`), Eigen::Vector3d (each
// component in the Range), nested groups and lists of groups. Messages read like the config
// reader's: `search.lrs_max_expansions = 0 is outside [1, 2e+09]`.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tn/core/config.hpp"
#include "tn/core/status.hpp"

namespace tn::fields {

/// One documented key.
struct Row {
  std::string key;     ///< Dotted path, lists as `name[].field`.
  std::string type;    ///< "number", "integer", "bool", "string", "list of numbers", "[x, y, z]", "list".
  std::string unit;    ///< "" where dimensionless.
  std::string value;   ///< The default (the struct's value when documented).
  std::string bounds;  ///< "[1, 64]", "one of: a, b", "" where unbounded.
  std::string text;    ///< What it does.
};

namespace detail {
std::string join(const std::string& prefix, std::string_view key);
std::string number_text(double v);
std::string choices_text(const std::vector<std::string>& allowed);
}  // namespace detail

/// Reads the fields present in a config node (absent keys keep their value).
class Loader {
 public:
  explicit Loader(const ConfigNode& node) : node_(node) {}
  const Status& status() const { return status_; }

  void operator()(std::string_view key, double& v, Range r, std::string_view unit, std::string_view) {
    if (status_.ok()) status_ = node_.get(key, v, r, unit);
  }
  void operator()(std::string_view key, int& v, Range r, std::string_view unit, std::string_view) {
    if (status_.ok()) status_ = node_.get(key, v, r, unit);
  }
  void operator()(std::string_view key, std::int64_t& v, Range r, std::string_view unit, std::string_view);
  void operator()(std::string_view key, bool& v, std::string_view) {
    if (status_.ok()) status_ = node_.get(key, v);
  }
  template <typename E>
  void choice(std::string_view key, E& v, std::initializer_list<std::pair<std::string_view, E>> names,
              std::string_view) {
    if (!status_.ok() || !node_.has(key)) return;
    std::string text;
    status_ = node_.get(key, text);
    if (!status_.ok()) return;
    std::string all;
    for (const auto& [n, e] : names) {
      if (text == n) {
        v = e;
        return;
      }
      all += (all.empty() ? "" : ", ") + std::string(n);
    }
    status_ = InvalidArgument(node_.where(key), ": ", detail::join(node_.prefix(), key), " = ", text,
                              " is not one of {", all, "}");
  }
  void operator()(std::string_view key, std::string& v, std::initializer_list<std::string_view> allowed,
                  std::string_view) {
    if (status_.ok()) status_ = node_.get(key, v, allowed);
  }
  void operator()(std::string_view key, std::vector<double>& v, Range r, std::string_view unit, std::size_t max_count,
                  std::string_view) {
    if (!status_.ok()) return;
    status_ = node_.get(key, v, r, unit);
    if (status_.ok() && v.size() > max_count)
      status_ = InvalidArgument(node_.where(key), ": ", detail::join(node_.prefix(), key), " has ", v.size(),
                                " entries, at most ", max_count);
  }
  void operator()(std::string_view key, Eigen::Vector3d& v, Range r, std::string_view unit, std::string_view) {
    if (status_.ok()) status_ = node_.get(key, v, r, unit);
  }
  template <typename T>
  void group(std::string_view key, T& sub) {
    if (!status_.ok()) return;
    auto c = node_.child(key);
    if (!c) {
      status_ = c.status();
      return;
    }
    Loader inner(*c);
    sub.fields(inner);
    status_ = inner.status();
  }
  template <typename T>
  void list(std::string_view key, std::vector<T>& items, std::size_t min_count, std::size_t max_count,
            std::string_view) {
    if (!status_.ok() || !node_.has(key)) return;
    auto seq = node_.sequence(key);
    if (!seq) {
      status_ = seq.status();
      return;
    }
    if (seq->size() < min_count || seq->size() > max_count) {
      status_ = InvalidArgument(node_.where(key), ": ", detail::join(node_.prefix(), key), " needs ", min_count, " to ",
                                max_count, " entries");
      return;
    }
    std::vector<T> out;
    for (const ConfigNode& e : *seq) {
      T item;
      Loader inner(e);
      item.fields(inner);
      if (!inner.status().ok()) {
        status_ = inner.status();
        return;
      }
      out.push_back(item);
    }
    items = std::move(out);
  }
  void note(const Row&) {}  ///< Keys loaded by hand are the owner's to load.

 private:
  const ConfigNode& node_;
  Status status_;
};

/// Checks every field's bound on values set in code (the config reader checks them on load).
class Checker {
 public:
  explicit Checker(std::string prefix) : prefix_(std::move(prefix)) {}
  const Status& status() const { return status_; }

  void operator()(std::string_view key, double v, Range r, std::string_view unit, std::string_view) {
    if (status_.ok() && !(std::isfinite(v) && r.contains(v))) outside(key, detail::number_text(v), r, unit);
  }
  void operator()(std::string_view key, int v, Range r, std::string_view unit, std::string_view) {
    if (status_.ok() && !r.contains(v)) outside(key, std::to_string(v), r, unit);
  }
  void operator()(std::string_view key, std::int64_t v, Range r, std::string_view unit, std::string_view) {
    if (status_.ok() && !r.contains(static_cast<double>(v))) outside(key, std::to_string(v), r, unit);
  }
  void operator()(std::string_view, bool, std::string_view) {}
  template <typename E>
  void choice(std::string_view, E, std::initializer_list<std::pair<std::string_view, E>>, std::string_view) {}
  void operator()(std::string_view key, const std::string& v, std::initializer_list<std::string_view> allowed,
                  std::string_view);
  void operator()(std::string_view key, const std::vector<double>& v, Range r, std::string_view unit,
                  std::size_t max_count, std::string_view);
  void operator()(std::string_view key, const Eigen::Vector3d& v, Range r, std::string_view unit, std::string_view);
  template <typename T>
  void group(std::string_view key, T& sub) {
    if (!status_.ok()) return;
    Checker inner(detail::join(prefix_, key));
    sub.fields(inner);
    status_ = inner.status();
  }
  template <typename T>
  void list(std::string_view key, std::vector<T>& items, std::size_t min_count, std::size_t max_count,
            std::string_view) {
    if (!status_.ok()) return;
    const std::string path = detail::join(prefix_, key);
    if (items.size() < min_count || items.size() > max_count) {
      status_ = InvalidArgument(path, " needs ", min_count, " to ", max_count, " entries, has ", items.size());
      return;
    }
    for (std::size_t i = 0; i < items.size() && status_.ok(); ++i) {
      Checker inner(path + "[" + std::to_string(i) + "]");
      items[i].fields(inner);
      status_ = inner.status();
    }
  }
  void note(const Row&) {}  ///< Keys loaded by hand are the owner's to check.

 private:
  void outside(std::string_view key, const std::string& value, const Range& r, std::string_view unit);
  std::string prefix_;
  Status status_;
};

/// Collects one Row per field.
class Documenter {
 public:
  explicit Documenter(std::string prefix) : prefix_(std::move(prefix)) {}
  const std::vector<Row>& rows() const { return rows_; }

  void operator()(std::string_view key, double v, Range r, std::string_view unit, std::string_view text);
  void operator()(std::string_view key, int v, Range r, std::string_view unit, std::string_view text);
  void operator()(std::string_view key, std::int64_t v, Range r, std::string_view unit, std::string_view text);
  void operator()(std::string_view key, bool v, std::string_view text);
  template <typename E>
  void choice(std::string_view key, E v, std::initializer_list<std::pair<std::string_view, E>> names,
              std::string_view text) {
    Row row{detail::join(prefix_, key), "string", "", "", "one of:", std::string(text)};
    for (const auto& [n, e] : names) {
      row.bounds += (row.bounds.size() > 7 ? ", " : " ") + std::string(n);
      if (e == v) row.value = std::string(n);
    }
    rows_.push_back(std::move(row));
  }
  void operator()(std::string_view key, const std::string& v, std::initializer_list<std::string_view> allowed,
                  std::string_view text);
  void operator()(std::string_view key, const std::vector<double>& v, Range r, std::string_view unit,
                  std::size_t max_count, std::string_view text);
  void operator()(std::string_view key, const Eigen::Vector3d& v, Range r, std::string_view unit,
                  std::string_view text);
  template <typename T>
  void group(std::string_view key, T& sub) {
    Documenter inner(detail::join(prefix_, key));
    sub.fields(inner);
    rows_.insert(rows_.end(), inner.rows().begin(), inner.rows().end());
  }
  template <typename T>
  void list(std::string_view key, std::vector<T>& items, std::size_t min_count, std::size_t max_count,
            std::string_view text);
  /// A key loaded by hand (not a field): documented all the same.
  void note(Row row) {
    row.key = detail::join(prefix_, row.key);
    rows_.push_back(std::move(row));
  }

 private:
  std::string prefix_;
  std::vector<Row> rows_;
};

/// Loads the fields of `opts` present in `node`.
template <typename T>
Status load(T& opts, const ConfigNode& node) {
  Loader l(node);
  opts.fields(l);
  return l.status();
}

/// Checks every field of `opts`; messages name `prefix.key`. (`fields` is a non-const member
/// template shared with the loader: the check visits a copy.)
template <typename T>
Status check(const T& opts, const std::string& prefix) {
  T copy = opts;
  Checker c(prefix);
  copy.fields(c);
  return c.status();
}

/// One row per field of `opts` (its values are the defaults shown), keys under `prefix`.
template <typename T>
std::vector<Row> document(T opts, const std::string& prefix = "") {
  Documenter d(prefix);
  opts.fields(d);
  return d.rows();
}

/// The rows as a Markdown table (key, unit, default, bounds, description).
std::string to_markdown(const std::vector<Row>& rows);

template <typename T>
void Documenter::list(std::string_view key, std::vector<T>& items, std::size_t min_count, std::size_t max_count,
                      std::string_view text) {
  const std::string path = detail::join(prefix_, key);
  std::string value = "[";
  for (std::size_t i = 0; i < items.size(); ++i) {
    Documenter one("");
    items[i].fields(one);
    value += i ? ", {" : "{";
    for (std::size_t k = 0; k < one.rows().size(); ++k)
      value += (k ? ", " : "") + one.rows()[k].key + ": " + one.rows()[k].value;
    value += "}";
  }
  value += "]";
  rows_.push_back(Row{path, "list", "", value, str(min_count, " to ", max_count, " entries"), std::string(text)});
  T item = items.empty() ? T{} : items.front();
  Documenter inner(path + "[]");
  item.fields(inner);
  rows_.insert(rows_.end(), inner.rows().begin(), inner.rows().end());
}

}  // namespace tn::fields
