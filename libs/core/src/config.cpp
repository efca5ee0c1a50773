#include "tn/core/config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

namespace tn {

struct ConfigNode::Impl {
  std::string file;
  YAML::Node root;
  std::set<std::string> used;  // dotted paths asked for (maps and leaves)
};

struct ConfigAccess {
  static const YAML::Node& node(const ConfigNode& n) { return *static_cast<YAML::Node*>(n.node_.get()); }
  static ConfigNode make(std::shared_ptr<ConfigNode::Impl> impl, YAML::Node node, std::string prefix) {
    return ConfigNode(std::move(impl), std::make_shared<YAML::Node>(node), std::move(prefix));
  }
};

namespace {

std::string fmt_num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string join(const std::string& prefix, std::string_view key) {
  if (prefix.empty()) return std::string(key);
  return prefix + "." + std::string(key);
}

std::string line_of(const std::string& file, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  if (m.line < 0) return file;
  return file + ":" + std::to_string(m.line + 1);
}

// Walks a dotted key; marks every intermediate map as used. Returns an undefined node if absent.
YAML::Node walk(const YAML::Node& start, std::string_view key, const std::string& prefix,
                std::set<std::string>& used) {
  // yaml-cpp: Node::operator= assigns *content*; rebinding needs reset(). Lookups go through
  // const nodes so that a missing key is not inserted.
  YAML::Node cur;
  cur.reset(start);
  std::string path = prefix;
  size_t pos = 0;
  while (true) {
    const size_t dot = key.find('.', pos);
    const std::string part(key.substr(pos, dot == std::string_view::npos ? std::string_view::npos : dot - pos));
    if (!cur.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    const YAML::Node& ccur = cur;
    const YAML::Node next = ccur[part];
    if (!next.IsDefined()) return YAML::Node(YAML::NodeType::Undefined);
    path = join(path, part);
    used.insert(path);
    cur.reset(next);
    if (dot == std::string_view::npos) return cur;
    pos = dot + 1;
  }
}

std::string scalar_text(const YAML::Node& n) {
  if (n.IsScalar()) return n.Scalar();
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a map";
  return "nothing";
}

bool parse_double(const YAML::Node& n, double& out) {
  if (!n.IsScalar()) return false;
  const std::string& s = n.Scalar();
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  if (end == s.c_str() || *end != '\0') {
    // YAML spellings of infinity/nan are refused on purpose: configs must be finite.
    return false;
  }
  return std::isfinite(out);
}

}  // namespace

bool Range::contains(double v) const {
  if (std::isnan(v)) return false;
  if (lo_open ? !(v > lo) : !(v >= lo)) return false;
  if (hi_open ? !(v < hi) : !(v <= hi)) return false;
  return true;
}

std::string Range::to_string() const {
  return str(lo_open ? "(" : "[", fmt_num(lo), ", ", fmt_num(hi), hi_open ? ")" : "]");
}

Expected<ConfigNode> ConfigNode::parse(const std::string& text, const std::string& name) {
  auto impl = std::make_shared<Impl>();
  impl->file = name;
  try {
    impl->root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const int line = e.mark.line >= 0 ? e.mark.line + 1 : 0;
    return InvalidArgument(name, line > 0 ? ":" + std::to_string(line) : "", ": malformed YAML: ", e.msg);
  }
  if (impl->root.IsNull() || !impl->root.IsDefined()) impl->root = YAML::Node(YAML::NodeType::Map);
  if (!impl->root.IsMap()) return InvalidArgument(name, ": the document must be a map of keys");
  YAML::Node root = impl->root;
  return ConfigAccess::make(impl, root, "");
}

Expected<ConfigNode> ConfigNode::load_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error(ErrorCode::kNotFound, path, ": cannot open config file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse(ss.str(), path);
}

const std::string& ConfigNode::file() const { return impl_->file; }

std::string ConfigNode::where() const { return line_of(impl_->file, ConfigAccess::node(*this)); }

std::string ConfigNode::where(std::string_view key) const {
  std::set<std::string> scratch;
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, scratch);
  return n.IsDefined() ? line_of(impl_->file, n) : where();
}

bool ConfigNode::has(std::string_view key) const {
  std::set<std::string> scratch;
  return walk(ConfigAccess::node(*this), key, prefix_, scratch).IsDefined();
}

Status ConfigNode::get(std::string_view key, double& out, Range range, std::string_view unit) const {
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  if (!n.IsDefined()) return Status::Ok();
  const std::string full = join(prefix_, key);
  double v = 0;
  if (!parse_double(n, v))
    return InvalidArgument(line_of(impl_->file, n), ": ", full, " = ", scalar_text(n), " is not a finite number");
  if (!range.contains(v))
    return InvalidArgument(line_of(impl_->file, n), ": ", full, " = ", fmt_num(v), " is outside ", range.to_string(),
                           unit.empty() ? "" : " ", unit);
  out = v;
  return Status::Ok();
}

Status ConfigNode::get(std::string_view key, int& out, Range range, std::string_view unit) const {
  double v = out;
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  if (!n.IsDefined()) return Status::Ok();
  TN_RETURN_IF_ERROR(get(key, v, range, unit));
  if (v != std::floor(v) || std::fabs(v) > 2e9)
    return InvalidArgument(line_of(impl_->file, n), ": ", join(prefix_, key), " = ", n.Scalar(),
                           " is not an integer");
  out = static_cast<int>(v);
  return Status::Ok();
}

Status ConfigNode::get(std::string_view key, bool& out) const {
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  if (!n.IsDefined()) return Status::Ok();
  const std::string s = n.IsScalar() ? n.Scalar() : "";
  if (s == "true" || s == "True" || s == "yes" || s == "on") {
    out = true;
  } else if (s == "false" || s == "False" || s == "no" || s == "off") {
    out = false;
  } else {
    return InvalidArgument(line_of(impl_->file, n), ": ", join(prefix_, key), " = ", scalar_text(n),
                           " is not true or false");
  }
  return Status::Ok();
}

Status ConfigNode::get(std::string_view key, std::string& out, std::initializer_list<std::string_view> allowed) const {
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  if (!n.IsDefined()) return Status::Ok();
  if (!n.IsScalar())
    return InvalidArgument(line_of(impl_->file, n), ": ", join(prefix_, key), " must be a string, not ",
                           scalar_text(n));
  const std::string& s = n.Scalar();
  if (allowed.size() > 0) {
    bool found = false;
    std::string list;
    for (auto a : allowed) {
      found = found || a == s;
      list += (list.empty() ? "" : ", ") + std::string(a);
    }
    if (!found)
      return InvalidArgument(line_of(impl_->file, n), ": ", join(prefix_, key), " = ", s, " is not one of {", list,
                             "}");
  }
  out = s;
  return Status::Ok();
}

Status ConfigNode::get(std::string_view key, std::vector<double>& out, Range range, std::string_view unit) const {
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  if (!n.IsDefined()) return Status::Ok();
  const std::string full = join(prefix_, key);
  if (!n.IsSequence())
    return InvalidArgument(line_of(impl_->file, n), ": ", full, " must be a list of numbers, not ", scalar_text(n));
  std::vector<double> vals;
  for (size_t i = 0; i < n.size(); ++i) {
    double v = 0;
    if (!parse_double(n[i], v))
      return InvalidArgument(line_of(impl_->file, n[i]), ": ", full, "[", i, "] = ", scalar_text(n[i]),
                             " is not a finite number");
    if (!range.contains(v))
      return InvalidArgument(line_of(impl_->file, n[i]), ": ", full, "[", i, "] = ", fmt_num(v), " is outside ",
                             range.to_string(), unit.empty() ? "" : " ", unit);
    vals.push_back(v);
  }
  out = std::move(vals);
  return Status::Ok();
}

Status ConfigNode::get(std::string_view key, Eigen::Vector3d& out, Range range, std::string_view unit) const {
  std::vector<double> v;
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  if (!n.IsDefined()) return Status::Ok();
  TN_RETURN_IF_ERROR(get(key, v, range, unit));
  if (v.size() != 3)
    return InvalidArgument(line_of(impl_->file, n), ": ", join(prefix_, key), " must be [x, y, z], got ", v.size(),
                           " numbers");
  out = Eigen::Vector3d(v[0], v[1], v[2]);
  return Status::Ok();
}

Expected<ConfigNode> ConfigNode::child(std::string_view key) const {
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  const std::string full = join(prefix_, key);
  if (!n.IsDefined() || n.IsNull()) return ConfigAccess::make(impl_, YAML::Node(YAML::NodeType::Map), full);
  if (!n.IsMap())
    return InvalidArgument(line_of(impl_->file, n), ": ", full, " must be a map of keys, not ", scalar_text(n));
  return ConfigAccess::make(impl_, n, full);
}

Expected<std::vector<ConfigNode>> ConfigNode::sequence(std::string_view key) const {
  YAML::Node n = walk(ConfigAccess::node(*this), key, prefix_, impl_->used);
  const std::string full = join(prefix_, key);
  std::vector<ConfigNode> out;
  if (!n.IsDefined() || n.IsNull()) return out;
  if (!n.IsSequence())
    return InvalidArgument(line_of(impl_->file, n), ": ", full, " must be a list, not ", scalar_text(n));
  for (size_t i = 0; i < n.size(); ++i) {
    const std::string p = full + "[" + std::to_string(i) + "]";
    impl_->used.insert(p);
    out.push_back(ConfigAccess::make(impl_, n[i], p));
  }
  return out;
}

namespace {
Status check_unused(const std::string& file, const YAML::Node& n, const std::string& path,
                    const std::set<std::string>& used) {
  if (n.IsMap()) {
    for (auto it = n.begin(); it != n.end(); ++it) {
      const std::string k = it->first.as<std::string>();
      const std::string p = join(path, k);
      if (!used.count(p)) return InvalidArgument(line_of(file, it->first), ": unknown key '", p, "'");
      TN_RETURN_IF_ERROR(check_unused(file, it->second, p, used));
    }
  } else if (n.IsSequence()) {
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string p = path + "[" + std::to_string(i) + "]";
      if (used.count(p)) TN_RETURN_IF_ERROR(check_unused(file, n[i], p, used));
    }
  }
  return Status::Ok();
}
}  // namespace

Status ConfigNode::finish() const { return check_unused(impl_->file, impl_->root, "", impl_->used); }

}  // namespace tn
