// JSON reading uses nlohmann::json (Debian nlohmann-json3-dev, kept private to this file): a
// thoroughly tested parser with line/column syntax errors, so we only write the schema checks.
// Writing is our own (a fixed key order and layout; strings and shortest round-trip doubles through
// tn/core/json_write.hpp, the one JSON writer).
#include "tn/trajectory/json.hpp"

#include <array>
#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <system_error>

#include "tn/core/json_write.hpp"

namespace tn::traj {
namespace {

constexpr std::array<const char*, 6> kStages = {"lqmt", "search", "corridor", "se3", "r3", "verify"};

void put_number(std::string& out, double x) { tn::json::append_number(out, x); }
void put_string(std::string& out, const std::string& s) { tn::json::append_string(out, s); }

using Json = nlohmann::json;

// Schema checking with key paths in every message.
class Reader {
 public:
  explicit Reader(std::string name) : name_(std::move(name)) {}

  Status fail(const std::string& path, const std::string& what) const {
    return InvalidArgument(name_, ": ", path.empty() ? std::string("top level") : path, ": ", what);
  }

  Status object(const Json& j, const std::string& path) const {
    return j.is_object() ? Status::Ok() : fail(path, str("expected an object, got ", j.type_name()));
  }

  Status member(const Json& obj, const std::string& path, const char* key, const Json*& out) const {
    const auto it = obj.find(key);
    if (it == obj.end()) return fail(join(path, key), "missing key");
    out = &*it;
    return Status::Ok();
  }

  Status only_keys(const Json& obj, const std::string& path, std::initializer_list<const char*> keys) const {
    for (const auto& [k, v] : obj.items()) {
      bool known = false;
      for (const char* key : keys) known = known || k == key;
      if (!known) return fail(join(path, k.c_str()), "unknown key");
    }
    return Status::Ok();
  }

  Status number(const Json& j, const std::string& path, double& out) const {
    if (!j.is_number()) return fail(path, str("expected a number, got ", j.type_name()));
    out = j.get<double>();
    if (!std::isfinite(out)) return fail(path, "number is not finite");
    return Status::Ok();
  }

  Status number_key(const Json& obj, const std::string& path, const char* key, double& out) const {
    const Json* j;
    TN_RETURN_IF_ERROR(member(obj, path, key, j));
    return number(*j, join(path, key), out);
  }

  Status string_key(const Json& obj, const std::string& path, const char* key, std::string& out) const {
    const Json* j;
    TN_RETURN_IF_ERROR(member(obj, path, key, j));
    if (!j->is_string()) return fail(join(path, key), str("expected a string, got ", j->type_name()));
    out = j->get<std::string>();
    return Status::Ok();
  }

  static std::string join(const std::string& path, const char* key) {
    return path.empty() ? std::string(key) : path + "." + key;
  }

 private:
  std::string name_;
};

Status parse_piece(const Reader& r, const Json& j, const std::string& path, Piece& piece) {
  TN_RETURN_IF_ERROR(r.object(j, path));
  TN_RETURN_IF_ERROR(r.only_keys(j, path, {"duration", "kind", "coeffs"}));
  TN_RETURN_IF_ERROR(r.number_key(j, path, "duration", piece.duration));
  if (!(piece.duration > 0)) return r.fail(Reader::join(path, "duration"), str("must be > 0, got ", piece.duration));
  std::string kind;
  TN_RETURN_IF_ERROR(r.string_key(j, path, "kind", kind));
  if (kind == "R3") {
    piece.kind = PieceKind::kR3;
  } else if (kind == "SE3") {
    piece.kind = PieceKind::kSE3;
  } else {
    return r.fail(Reader::join(path, "kind"), str("expected \"R3\" or \"SE3\", got \"", kind, "\""));
  }
  const Json* c;
  TN_RETURN_IF_ERROR(r.member(j, path, "coeffs", c));
  const std::string cpath = Reader::join(path, "coeffs");
  if (!c->is_array() || c->size() != 3) {
    return r.fail(cpath, c->is_array() ? str("expected 3 rows (x, y, z), got ", c->size())
                                       : str("expected an array, got ", c->type_name()));
  }
  for (int axis = 0; axis < 3; ++axis) {
    const Json& row = (*c)[axis];
    const std::string rpath = str(cpath, "[", axis, "]");
    if (!row.is_array() || row.size() != static_cast<std::size_t>(kNumCoeffs)) {
      return r.fail(rpath, row.is_array() ? str("expected ", kNumCoeffs, " numbers, got ", row.size())
                                          : str("expected an array, got ", row.type_name()));
    }
    for (int k = 0; k < kNumCoeffs; ++k) {
      TN_RETURN_IF_ERROR(r.number(row[k], str(rpath, "[", k, "]"), piece.coeffs(axis, k)));
    }
  }
  return Status::Ok();
}

}  // namespace

std::string to_json(const PlanRecord& rec) {
  std::string o;
  o.reserve(256 + rec.traj.size() * 600);
  o += "{\"format\": ";
  put_string(o, kPlanFormat);
  o += ", \"status\": ";
  put_string(o, rec.ok ? "ok" : "failed");
  o += ", \"reason\": ";
  put_string(o, rec.reason);
  if (!rec.method.empty()) {
    o += ", \"method\": ";
    put_string(o, rec.method);
  }
  o += ",\n \"planning_time_s\": ";
  put_number(o, rec.planning_time_s);
  o += ", \"map_build_s\": ";
  put_number(o, rec.map_build_s);
  o += ",\n \"timing_s\": {";
  bool first = true;
  const auto put_stage = [&](const std::string& key, double v) {
    if (!first) o += ", ";
    first = false;
    put_string(o, key);
    o += ": ";
    put_number(o, v);
  };
  for (const char* s : kStages) {
    const auto it = rec.timing_s.find(s);
    put_stage(s, it == rec.timing_s.end() ? 0.0 : it->second);
  }
  for (const auto& [k, v] : rec.timing_s) {
    bool standard = false;
    for (const char* s : kStages) standard = standard || k == s;
    if (!standard) put_stage(k, v);
  }
  o += "},\n \"body\": {\"radius\": ";
  put_number(o, rec.radius);
  o += ", \"half_height\": ";
  put_number(o, rec.half_height);
  o += "},\n \"limits\": {\"v_max\": ";
  put_number(o, rec.v_max);
  o += ", \"a_max\": ";
  put_number(o, rec.a_max);
  o += ", \"j_max\": ";
  put_number(o, rec.j_max);
  o += "}";
  if (!rec.blocks.empty()) {
    const auto put_vec = [&](const Eigen::Vector3d& v) {
      o += "[";
      for (int i = 0; i < 3; ++i) {
        if (i) o += ", ";
        put_number(o, v[i]);
      }
      o += "]";
    };
    o += ",\n \"blocks\": [";
    for (std::size_t b = 0; b < rec.blocks.size(); ++b) {
      const BlockSpan& bs = rec.blocks[b];
      o += b ? ", {\"t_begin\": " : "{\"t_begin\": ";
      put_number(o, bs.t_begin);
      o += ", \"t_end\": ";
      put_number(o, bs.t_end);
      o += ", \"seeds\": [";
      for (std::size_t k = 0; k < bs.seed_directions.size() && k < bs.seed_midpoints.size(); ++k) {
        o += k ? ", {\"direction\": " : "{\"direction\": ";
        put_vec(bs.seed_directions[k]);
        o += ", \"midpoint\": ";
        put_vec(bs.seed_midpoints[k]);
        o += "}";
      }
      o += "]}";
    }
    o += "]";
  }
  o += ",\n \"pieces\": [";
  if (rec.ok) {
    for (std::size_t i = 0; i < rec.traj.size(); ++i) {
      const Piece& p = rec.traj.pieces()[i];
      o += i ? ",\n  " : "\n  ";
      o += "{\"duration\": ";
      put_number(o, p.duration);
      o += ", \"kind\": ";
      put_string(o, to_string(p.kind));
      o += ", \"coeffs\": [";
      for (int axis = 0; axis < 3; ++axis) {
        o += axis ? ", [" : "[";
        for (int k = 0; k < kNumCoeffs; ++k) {
          if (k) o += ", ";
          put_number(o, p.coeffs(axis, k));
        }
        o += "]";
      }
      o += "]}";
    }
  }
  o += "]}\n";
  return o;
}

Expected<PlanRecord> parse_plan_json(const std::string& text, const std::string& name) {
  const Reader r(name);
  Json doc;
  try {
    doc = Json::parse(text);
  } catch (const Json::exception& e) {
    // e.what() reads "[json.exception.parse_error.101] parse error at line 3, column 5: ...".
    return InvalidArgument(name, ": invalid JSON: ", e.what());
  }
  try {
    PlanRecord rec;
    TN_RETURN_IF_ERROR(r.object(doc, ""));
    TN_RETURN_IF_ERROR(r.only_keys(doc, "",
                                   {"format", "status", "reason", "method", "planning_time_s", "map_build_s",
                                    "timing_s", "body", "limits", "blocks", "pieces"}));
    std::string format, status;
    TN_RETURN_IF_ERROR(r.string_key(doc, "", "format", format));
    if (format != kPlanFormat) {
      return r.fail("format", str("expected \"", kPlanFormat, "\", got \"", format, "\""));
    }
    TN_RETURN_IF_ERROR(r.string_key(doc, "", "status", status));
    if (status != "ok" && status != "failed") {
      return r.fail("status", str("expected \"ok\" or \"failed\", got \"", status, "\""));
    }
    rec.ok = status == "ok";
    TN_RETURN_IF_ERROR(r.string_key(doc, "", "reason", rec.reason));
    if (doc.contains("method")) TN_RETURN_IF_ERROR(r.string_key(doc, "", "method", rec.method));
    TN_RETURN_IF_ERROR(r.number_key(doc, "", "planning_time_s", rec.planning_time_s));
    TN_RETURN_IF_ERROR(r.number_key(doc, "", "map_build_s", rec.map_build_s));

    const Json* timing;
    TN_RETURN_IF_ERROR(r.member(doc, "", "timing_s", timing));
    TN_RETURN_IF_ERROR(r.object(*timing, "timing_s"));
    for (const char* s : kStages) TN_RETURN_IF_ERROR(r.number_key(*timing, "timing_s", s, rec.timing_s[s]));
    for (const auto& [k, v] : timing->items()) {
      if (!rec.timing_s.count(k)) TN_RETURN_IF_ERROR(r.number(v, "timing_s." + k, rec.timing_s[k]));
    }

    const Json* body;
    TN_RETURN_IF_ERROR(r.member(doc, "", "body", body));
    TN_RETURN_IF_ERROR(r.object(*body, "body"));
    TN_RETURN_IF_ERROR(r.only_keys(*body, "body", {"radius", "half_height"}));
    TN_RETURN_IF_ERROR(r.number_key(*body, "body", "radius", rec.radius));
    TN_RETURN_IF_ERROR(r.number_key(*body, "body", "half_height", rec.half_height));

    const Json* limits;
    TN_RETURN_IF_ERROR(r.member(doc, "", "limits", limits));
    TN_RETURN_IF_ERROR(r.object(*limits, "limits"));
    TN_RETURN_IF_ERROR(r.only_keys(*limits, "limits", {"v_max", "a_max", "j_max"}));
    TN_RETURN_IF_ERROR(r.number_key(*limits, "limits", "v_max", rec.v_max));
    TN_RETURN_IF_ERROR(r.number_key(*limits, "limits", "a_max", rec.a_max));
    TN_RETURN_IF_ERROR(r.number_key(*limits, "limits", "j_max", rec.j_max));

    if (doc.contains("blocks")) {
      const Json& blocks = doc["blocks"];
      if (!blocks.is_array()) return r.fail("blocks", str("expected an array, got ", blocks.type_name()));
      for (std::size_t b = 0; b < blocks.size(); ++b) {
        const std::string where = str("blocks[", b, "]");
        const Json& jb = blocks[b];
        TN_RETURN_IF_ERROR(r.object(jb, where));
        TN_RETURN_IF_ERROR(r.only_keys(jb, where, {"t_begin", "t_end", "seeds"}));
        BlockSpan bs;
        TN_RETURN_IF_ERROR(r.number_key(jb, where, "t_begin", bs.t_begin));
        TN_RETURN_IF_ERROR(r.number_key(jb, where, "t_end", bs.t_end));
        const Json* seeds;
        TN_RETURN_IF_ERROR(r.member(jb, where, "seeds", seeds));
        if (!seeds->is_array()) return r.fail(where + ".seeds", "expected an array");
        for (std::size_t k = 0; k < seeds->size(); ++k) {
          const std::string ws = str(where, ".seeds[", k, "]");
          const Json& js = (*seeds)[k];
          TN_RETURN_IF_ERROR(r.object(js, ws));
          TN_RETURN_IF_ERROR(r.only_keys(js, ws, {"direction", "midpoint"}));
          Eigen::Vector3d d, m;
          for (const auto& [key, out] : {std::pair<const char*, Eigen::Vector3d*>{"direction", &d}, {"midpoint", &m}}) {
            const Json* v;
            TN_RETURN_IF_ERROR(r.member(js, ws, key, v));
            if (!v->is_array() || v->size() != 3) return r.fail(ws + "." + key, "expected [x, y, z]");
            for (int i = 0; i < 3; ++i)
              TN_RETURN_IF_ERROR(r.number((*v)[static_cast<std::size_t>(i)], ws + "." + key, (*out)[i]));
          }
          bs.seed_directions.push_back(d);
          bs.seed_midpoints.push_back(m);
        }
        rec.blocks.push_back(std::move(bs));
      }
    }

    const Json* pieces;
    TN_RETURN_IF_ERROR(r.member(doc, "", "pieces", pieces));
    if (!pieces->is_array()) return r.fail("pieces", str("expected an array, got ", pieces->type_name()));
    if (!rec.ok && rec.reason.empty()) return r.fail("reason", "status is \"failed\" but no reason is given");
    if (rec.ok && pieces->empty()) return r.fail("pieces", "status is \"ok\" but there are no pieces");
    if (!rec.ok && !pieces->empty()) return r.fail("pieces", "status is \"failed\" but pieces are present");
    std::vector<Piece> out(pieces->size());
    for (std::size_t i = 0; i < out.size(); ++i) {
      TN_RETURN_IF_ERROR(parse_piece(r, (*pieces)[i], str("pieces[", i, "]"), out[i]));
    }
    rec.traj = Trajectory(std::move(out));
    return rec;
  } catch (const std::exception& e) {  // defensive: nlohmann accessors after the checks above
    return Error(ErrorCode::kInternal, name, ": unexpected JSON error: ", e.what());
  }
}

Status write_plan_json(const std::string& path, const PlanRecord& rec) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) return Error(ErrorCode::kIo, path, ": cannot open ", tmp, " for writing");
    const std::string text = to_json(rec);
    f.write(text.data(), static_cast<std::streamsize>(text.size()));
    f.flush();
    if (!f) return Error(ErrorCode::kIo, path, ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return Error(ErrorCode::kIo, path, ": cannot rename ", tmp, " into place");
  }
  return Status::Ok();
}

Expected<PlanRecord> read_plan_json(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Error(ErrorCode::kNotFound, path, ": cannot open trajectory file");
  std::ostringstream ss;
  ss << f.rdbuf();
  if (f.bad()) return Error(ErrorCode::kIo, path, ": read failed");
  return parse_plan_json(ss.str(), path);
}

}  // namespace tn::traj
