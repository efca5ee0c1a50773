#include "tn/map/mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <unordered_map>

#include "file_util.hpp"

namespace tn::map {

// ---------------------------------------------------------------------------------------------
// TriangleMesh

Aabb TriangleMesh::bounds() const {
  Aabb b;
  for (const auto& v : vertices) b.extend(v);
  return b;
}

void TriangleMesh::append(const TriangleMesh& other) {
  const int base = static_cast<int>(vertices.size());
  vertices.insert(vertices.end(), other.vertices.begin(), other.vertices.end());
  triangles.reserve(triangles.size() + other.triangles.size());
  for (const auto& t : other.triangles) triangles.push_back(t.array() + base);
}

double TriangleMesh::area() const {
  double a = 0;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    a += 0.5 * (corner(t, 1) - corner(t, 0)).cross(corner(t, 2) - corner(t, 0)).norm();
  }
  return a;
}

Status TriangleMesh::validate() const {
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite()) return InvalidArgument("mesh vertex ", i, " is not finite");
  }
  const int n = static_cast<int>(vertices.size());
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    for (int k = 0; k < 3; ++k) {
      if (triangles[t][k] < 0 || triangles[t][k] >= n)
        return InvalidArgument("mesh triangle ", t, " has vertex index ", triangles[t][k], " outside [0, ", n, ")");
    }
  }
  return Status::Ok();
}

// ---------------------------------------------------------------------------------------------
// Builders

namespace {
int cells_for(double length, double max_edge) {
  if (!(max_edge > 0) || !(length > 0)) return 1;
  return std::max(1, static_cast<int>(std::ceil(length / max_edge - 1e-9)));
}
}  // namespace

TriangleMesh make_quad(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2,
                       const Eigen::Vector3d& p3, double max_edge_m) {
  const int nu = cells_for(std::max((p1 - p0).norm(), (p2 - p3).norm()), max_edge_m);
  const int nv = cells_for(std::max((p3 - p0).norm(), (p2 - p1).norm()), max_edge_m);
  TriangleMesh m;
  m.vertices.reserve(static_cast<std::size_t>(nu + 1) * (nv + 1));
  for (int j = 0; j <= nv; ++j) {
    const double v = static_cast<double>(j) / nv;
    for (int i = 0; i <= nu; ++i) {
      const double u = static_cast<double>(i) / nu;
      m.vertices.push_back((1 - u) * (1 - v) * p0 + u * (1 - v) * p1 + u * v * p2 + (1 - u) * v * p3);
    }
  }
  auto id = [nu](int i, int j) { return j * (nu + 1) + i; };
  m.triangles.reserve(static_cast<std::size_t>(2) * nu * nv);
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      m.triangles.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      m.triangles.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return m;
}

namespace {
// The 8 corners of a box, corner bit a set = max on axis a.
Eigen::Vector3d box_corner(const Aabb& b, int bits) {
  return {(bits & 1) ? b.max.x() : b.min.x(), (bits & 2) ? b.max.y() : b.min.y(), (bits & 4) ? b.max.z() : b.min.z()};
}
// Faces of a box as corner-bit quads, counter-clockwise seen from outside.
constexpr int kBoxFaces[6][4] = {
    {0, 4, 6, 2},  // -x
    {1, 3, 7, 5},  // +x
    {0, 1, 5, 4},  // -y
    {2, 6, 7, 3},  // +y
    {0, 2, 3, 1},  // -z
    {4, 5, 7, 6},  // +z
};
}  // namespace

TriangleMesh make_box(const Aabb& box, double max_edge_m) {
  TriangleMesh m;
  for (const auto& f : kBoxFaces) {
    m.append(make_quad(box_corner(box, f[0]), box_corner(box, f[1]), box_corner(box, f[2]), box_corner(box, f[3]),
                       max_edge_m));
  }
  return m;
}

TriangleMesh make_room(const Aabb& box, double max_edge_m, bool closed_x, bool ceiling) {
  TriangleMesh m;
  for (int f = 0; f < 6; ++f) {
    if (!closed_x && f < 2) continue;
    if (!ceiling && f == 5) continue;
    const auto& q = kBoxFaces[f];
    // Reversed winding: normals point into the box.
    m.append(make_quad(box_corner(box, q[0]), box_corner(box, q[3]), box_corner(box, q[2]), box_corner(box, q[1]),
                       max_edge_m));
  }
  return m;
}

// ---------------------------------------------------------------------------------------------
// STL reading

namespace {

struct VertexKey {
  std::uint64_t x, y, z;
  bool operator==(const VertexKey&) const = default;
};
struct VertexKeyHash {
  std::size_t operator()(const VertexKey& k) const {
    std::uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
    h ^= k.y + 0x7F4A7C159E3779B9ull + (h << 6) + (h >> 2);
    h ^= k.z + 0x94D049BB133111EBull + (h << 6) + (h >> 2);
    return static_cast<std::size_t>(h);
  }
};

// Welds identical vertices while triangles are added.
class MeshBuilder {
 public:
  void reserve(std::size_t triangles) {
    mesh_.triangles.reserve(triangles);
    mesh_.vertices.reserve(triangles / 2 + 3);
    ids_.reserve(triangles / 2 + 3);
  }
  int vertex(const Eigen::Vector3d& p) {
    // +0.0 and -0.0 are the same point.
    const Eigen::Vector3d q = p + Eigen::Vector3d::Zero();
    const VertexKey key{std::bit_cast<std::uint64_t>(q.x() == 0 ? 0.0 : q.x()),
                        std::bit_cast<std::uint64_t>(q.y() == 0 ? 0.0 : q.y()),
                        std::bit_cast<std::uint64_t>(q.z() == 0 ? 0.0 : q.z())};
    auto [it, inserted] = ids_.try_emplace(key, static_cast<int>(mesh_.vertices.size()));
    if (inserted) mesh_.vertices.push_back(q);
    return it->second;
  }
  void triangle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    mesh_.triangles.emplace_back(vertex(a), vertex(b), vertex(c));
  }
  TriangleMesh take() { return std::move(mesh_); }

 private:
  TriangleMesh mesh_;
  std::unordered_map<VertexKey, int, VertexKeyHash> ids_;
};

std::uint32_t read_u32_le(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
float read_f32_le(const unsigned char* p) { return std::bit_cast<float>(read_u32_le(p)); }

constexpr std::size_t kBinaryHeader = 84;
constexpr std::size_t kBinaryRecord = 50;

Expected<TriangleMesh> parse_binary_stl(const std::string& path, const std::string& bytes) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::uint32_t n = read_u32_le(data + 80);
  MeshBuilder b;
  b.reserve(n);
  for (std::uint32_t t = 0; t < n; ++t) {
    const unsigned char* rec = data + kBinaryHeader + static_cast<std::size_t>(t) * kBinaryRecord;
    Eigen::Vector3d v[3];
    for (int k = 0; k < 3; ++k) {
      for (int a = 0; a < 3; ++a) v[k][a] = read_f32_le(rec + 12 + 12 * k + 4 * a);
      if (!v[k].allFinite()) return InvalidArgument(path, ": binary STL triangle ", t, " vertex ", k, " is not finite");
    }
    b.triangle(v[0], v[1], v[2]);
  }
  return b.take();
}

// A whitespace tokenizer that knows line numbers.
class Tokenizer {
 public:
  explicit Tokenizer(const std::string& s) : s_(s) {}
  bool next(std::string_view& tok) {
    skip_space();
    if (pos_ >= s_.size()) return false;
    const std::size_t b = pos_;
    while (pos_ < s_.size() && !is_space(s_[pos_])) ++pos_;
    tok = std::string_view(s_).substr(b, pos_ - b);
    tok_line_ = line_;
    return true;
  }
  /// Skips the rest of the current line (e.g. a solid's name).
  void skip_line() {
    while (pos_ < s_.size() && s_[pos_] != '\n') ++pos_;
  }
  int line() const { return tok_line_; }
  int current_line() const { return line_; }

 private:
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
  void skip_space() {
    while (pos_ < s_.size() && is_space(s_[pos_])) {
      if (s_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  const std::string& s_;
  std::size_t pos_ = 0;
  int line_ = 1;
  int tok_line_ = 1;
};

bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (std::tolower(static_cast<unsigned char>(a[i])) != std::tolower(static_cast<unsigned char>(b[i]))) return false;
  }
  return true;
}

bool parse_double(std::string_view tok, double& out) {
  const char* b = tok.data();
  const char* e = tok.data() + tok.size();
  if (b != e && *b == '+') ++b;  // from_chars rejects a leading '+'
  auto [ptr, ec] = std::from_chars(b, e, out);
  return ec == std::errc() && ptr == e;
}

Expected<TriangleMesh> parse_ascii_stl(const std::string& path, const std::string& bytes, const std::string& hint) {
  Tokenizer tz(bytes);
  MeshBuilder b;
  std::string_view tok;
  auto fail = [&](const auto&... what) -> Status {
    return InvalidArgument(path, ":", tz.line(), ": ", str(what...), hint);
  };
  auto eof = [&](const char* what) -> Status {
    return InvalidArgument(path, ":", tz.current_line(), ": unexpected end of file, expected ", what,
                           " (truncated file?)", hint);
  };
  auto expect = [&](const char* word) -> Status {
    if (!tz.next(tok)) return eof(word);
    if (!iequals(tok, word)) return fail("expected '", word, "', found '", tok, "'");
    return Status::Ok();
  };
  auto number = [&](double& out, const char* what) -> Status {
    if (!tz.next(tok)) return eof(what);
    if (!parse_double(tok, out)) return fail("'", tok, "' is not a number (", what, ")");
    if (!std::isfinite(out)) return fail(what, " '", tok, "' is not finite");
    return Status::Ok();
  };

  TN_RETURN_IF_ERROR(expect("solid"));
  tz.skip_line();
  std::size_t facets = 0;
  bool in_solid = true;
  while (true) {
    if (!tz.next(tok)) {
      if (in_solid) return eof("'facet' or 'endsolid'");
      break;
    }
    if (!in_solid) {
      if (!iequals(tok, "solid")) return fail("expected 'solid' or end of file, found '", tok, "'");
      in_solid = true;
      tz.skip_line();
      continue;
    }
    if (iequals(tok, "endsolid")) {
      in_solid = false;
      tz.skip_line();
      continue;
    }
    if (!iequals(tok, "facet")) return fail("expected 'facet' or 'endsolid', found '", tok, "'");
    TN_RETURN_IF_ERROR(expect("normal"));
    double nrm;
    for (int a = 0; a < 3; ++a) {
      // Normals are ignored, but must be numbers (NaN normals from some exporters are tolerated).
      if (!tz.next(tok)) return eof("a normal component");
      if (!parse_double(tok, nrm)) return fail("'", tok, "' is not a number (normal component)");
    }
    TN_RETURN_IF_ERROR(expect("outer"));
    TN_RETURN_IF_ERROR(expect("loop"));
    Eigen::Vector3d v[3];
    for (int k = 0; k < 3; ++k) {
      if (!tz.next(tok)) return eof("'vertex'");
      if (iequals(tok, "endloop")) return fail("facet ", facets, " has ", k, " vertices, expected 3");
      if (!iequals(tok, "vertex")) return fail("expected 'vertex', found '", tok, "'");
      for (int a = 0; a < 3; ++a) TN_RETURN_IF_ERROR(number(v[k][a], "vertex coordinate"));
    }
    if (!tz.next(tok)) return eof("'endloop'");
    if (iequals(tok, "vertex")) return fail("facet ", facets, " has more than 3 vertices");
    if (!iequals(tok, "endloop")) return fail("expected 'endloop', found '", tok, "'");
    TN_RETURN_IF_ERROR(expect("endfacet"));
    b.triangle(v[0], v[1], v[2]);
    ++facets;
  }
  return b.take();
}

bool starts_with_solid(const std::string& bytes) {
  std::size_t i = 0;
  while (i < bytes.size() && std::isspace(static_cast<unsigned char>(bytes[i]))) ++i;
  return bytes.size() - i >= 5 && iequals(std::string_view(bytes).substr(i, 5), "solid");
}

}  // namespace

Expected<TriangleMesh> load_stl(const std::string& path) {
  auto bytes = detail::read_whole_file(path);
  if (!bytes) return bytes.status();
  const std::string& s = *bytes;
  if (s.empty()) return InvalidArgument(path, ": empty file (not an STL)");

  bool binary_size_ok = false;
  std::uint32_t declared = 0;
  if (s.size() >= kBinaryHeader) {
    declared = read_u32_le(reinterpret_cast<const unsigned char*>(s.data()) + 80);
    binary_size_ok = s.size() == kBinaryHeader + kBinaryRecord * static_cast<std::size_t>(declared);
  }
  Expected<TriangleMesh> mesh = Status(ErrorCode::kInternal, "unset");
  if (binary_size_ok) {
    mesh = parse_binary_stl(path, s);
  } else if (starts_with_solid(s)) {
    std::string hint;
    if (s.size() >= kBinaryHeader)
      hint = str(" (not a binary STL either: a binary header would declare ", declared,
                 " triangles = ", kBinaryHeader + kBinaryRecord * static_cast<std::size_t>(declared),
                 " bytes, the file has ", s.size(), ")");
    mesh = parse_ascii_stl(path, s, hint);
  } else if (s.size() < kBinaryHeader) {
    return InvalidArgument(path, ": not an STL file: ", s.size(),
                           " bytes, too short for a binary STL header (84 bytes) and not ASCII ('solid ...')");
  } else {
    return InvalidArgument(path, ": malformed binary STL: the header declares ", declared, " triangles, i.e. ",
                           kBinaryHeader + kBinaryRecord * static_cast<std::size_t>(declared),
                           " bytes, but the file has ", s.size(), " bytes (truncated or wrong triangle count)");
  }
  if (!mesh) return mesh.status();
  if (mesh->empty()) return InvalidArgument(path, ": STL contains no triangles");
  return mesh;
}

// ---------------------------------------------------------------------------------------------
// STL writing

namespace {
void put_u32_le(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void put_f32_le(std::string& out, float f) { put_u32_le(out, std::bit_cast<std::uint32_t>(f)); }
}  // namespace

Status save_stl(const std::string& path, const TriangleMesh& mesh) {
  if (Status st = mesh.validate(); !st.ok()) return st.with_context(path);
  if (mesh.triangles.size() > 0xFFFFFFFFull) return InvalidArgument(path, ": too many triangles for STL");
  for (std::size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f f = mesh.vertices[i].cast<float>();
    if (!f.allFinite()) return InvalidArgument(path, ": vertex ", i, " does not fit a float32");
  }
  std::string out;
  out.reserve(kBinaryHeader + kBinaryRecord * mesh.triangles.size());
  std::string header = "binary STL written by threadneedle (tn::map::save_stl), metres";
  header.resize(80, ' ');
  out += header;
  put_u32_le(out, static_cast<std::uint32_t>(mesh.triangles.size()));
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Eigen::Vector3f a = mesh.corner(t, 0).cast<float>(), b = mesh.corner(t, 1).cast<float>(),
                          c = mesh.corner(t, 2).cast<float>();
    Eigen::Vector3f n = (b - a).cross(c - a);
    const float len = n.norm();
    n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
    for (const Eigen::Vector3f* v : std::initializer_list<const Eigen::Vector3f*>{&n, &a, &b, &c})
      for (int k = 0; k < 3; ++k) put_f32_le(out, (*v)[k]);
    out.push_back(0);
    out.push_back(0);
  }
  return detail::write_whole_file(path, out);
}

// ---------------------------------------------------------------------------------------------
// Surface sampling

namespace {

constexpr double kCoverFraction = 0.74;  // proven bound c = 0.74·spacing < 0.75·spacing (slack for rounding)

enum class Scheme { kBarycentric, kRows, kHex };

// How one triangle is sampled; shared by counting and sampling so both agree. The triangle is
// relabelled so that B-C is its longest edge and A the opposite vertex; in the 2-D frame
// (origin B, x along B→C, y towards A) B = (0, 0), C = (a, 0), A = (ax, H) with 0 ≤ ax ≤ a
// because the angles at B and C are at most 90°.
struct TrianglePlan {
  Scheme scheme = Scheme::kRows;
  Eigen::Vector3d A, B, C, e1, e2;
  double a = 0, ax = 0, H = 0;
  int n = 0;          // barycentric subdivisions
  int k = 0;          // rows: number of row intervals (k + 1 rows)
  double in_row = 0;  // rows: maximum spacing within a row
  std::size_t count = 0;
};

inline int ceil_div(double len, double step) {
  if (!(len > 0)) return 0;
  const double q = len / step;
  if (q > 1e8) return 100000000;  // absurd sizes: cap rather than overflow
  return static_cast<int>(std::ceil(q));
}

std::size_t rows_count(double a, int k, double in_row) {
  std::size_t n = 0;
  for (int i = 0; i <= k; ++i) {
    const double t = k > 0 ? static_cast<double>(i) / k : 0.0;
    n += static_cast<std::size_t>(ceil_div((1 - t) * a, in_row)) + 1;
  }
  return n;
}

// Closest point of the 2-D triangle B(0,0) C(a,0) A(ax,H) (counter-clockwise) to q.
Eigen::Vector2d closest_in_triangle(const Eigen::Vector2d& q, double a, double ax, double H) {
  const Eigen::Vector2d B(0, 0), C(a, 0), A(ax, H);
  auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
  if (cross(C - B, q - B) >= 0 && cross(A - C, q - C) >= 0 && cross(B - A, q - A) >= 0) return q;
  auto seg = [&](const Eigen::Vector2d& p0, const Eigen::Vector2d& p1) {
    const Eigen::Vector2d d = p1 - p0;
    const double l2 = d.squaredNorm();
    const double t = l2 > 0 ? std::clamp((q - p0).dot(d) / l2, 0.0, 1.0) : 0.0;
    return Eigen::Vector2d(p0 + t * d);
  };
  Eigen::Vector2d best = seg(B, C);
  for (const Eigen::Vector2d& cand : {seg(C, A), seg(A, B)})
    if ((cand - q).squaredNorm() < (best - q).squaredNorm()) best = cand;
  return best;
}

// Hexagonal lattice (spacing √3·c, covering radius c) anchored at B with rows parallel to BC. Every
// lattice point within c of the triangle is projected onto the triangle: for p in the triangle,
// its nearest lattice point q has |p − q| ≤ c, so q is kept, and projecting onto a convex set
// does not increase the distance to p (p is its own projection). Hence covering radius ≤ c.
template <typename Sink>
void hex_points(const TrianglePlan& pl, double c, Sink&& sink) {
  const double sx = std::sqrt(3.0) * c, sy = 1.5 * c;
  const double c2 = c * c * (1 + 1e-12);
  const int j0 = static_cast<int>(std::floor(-c / sy)), j1 = static_cast<int>(std::ceil((pl.H + c) / sy));
  for (int j = j0; j <= j1; ++j) {
    const double y = j * sy;
    if (y < -c || y > pl.H + c) continue;
    const double off = (j & 1) ? 0.5 * sx : 0.0;
    const int i0 = static_cast<int>(std::floor((-c - off) / sx)),
              i1 = static_cast<int>(std::ceil((pl.a + c - off) / sx));
    for (int i = i0; i <= i1; ++i) {
      const Eigen::Vector2d q(off + i * sx, y);
      const Eigen::Vector2d p = closest_in_triangle(q, pl.a, pl.ax, pl.H);
      if ((p - q).squaredNorm() <= c2) sink(p);
    }
  }
}

TrianglePlan plan_triangle(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1, const Eigen::Vector3d& p2, double c) {
  TrianglePlan pl;
  const double l01 = (p1 - p0).squaredNorm(), l12 = (p2 - p1).squaredNorm(), l20 = (p0 - p2).squaredNorm();
  if (l12 >= l01 && l12 >= l20) {
    pl.A = p0, pl.B = p1, pl.C = p2;
  } else if (l20 >= l01 && l20 >= l12) {
    pl.A = p1, pl.B = p2, pl.C = p0;
  } else {
    pl.A = p2, pl.B = p0, pl.C = p1;
  }
  const Eigen::Vector3d bc = pl.C - pl.B, ba = pl.A - pl.B;
  const double a2 = bc.squaredNorm();
  pl.a = std::sqrt(a2);
  const double cross = bc.cross(ba).norm();  // 2·area
  pl.H = pl.a > 0 ? cross / pl.a : 0.0;
  if (pl.a > 0) {
    pl.e1 = bc / pl.a;
    pl.ax = ba.dot(pl.e1);
    const Eigen::Vector3d perp = ba - pl.ax * pl.e1;
    const double pn = perp.norm();
    pl.e2 = pn > 0 ? Eigen::Vector3d(perp / pn) : Eigen::Vector3d::Zero();
  }

  // Rows: k intervals of height r = H/k < c, in-row spacing d = 2·sqrt(c² − r²), so that every
  // point is within sqrt(r² + (d/2)²) = c of a sample of the row below it. Try a few k.
  pl.scheme = Scheme::kRows;
  pl.count = std::numeric_limits<std::size_t>::max();
  const int kmin = static_cast<int>(std::floor(pl.H / c)) + 1;
  const int kbal = std::max(kmin, ceil_div(pl.H, c / std::sqrt(2.0)));
  for (int k : {kmin, kmin + 1, kmin + 2, kbal}) {
    const double r = pl.H > 0 ? pl.H / k : 0.0;
    const double d = 2.0 * std::sqrt(std::max(0.0, c * c - r * r));
    if (!(d > 0) || k > 100000000) continue;
    const std::size_t n = rows_count(pl.a, pl.H > 0 ? k : 0, d);
    if (n < pl.count) pl.count = n, pl.k = pl.H > 0 ? k : 0, pl.in_row = d;
  }

  if (cross > 0) {
    // Barycentric grid: n×n similar sub-triangles, each with covering radius ρ/n ≤ c, where ρ is
    // the triangle's circumradius if it is not obtuse, else at most half its longest edge.
    const double b2 = (pl.A - pl.C).squaredNorm(), cc2 = ba.squaredNorm();
    const double rho = (b2 + cc2 >= a2) ? pl.a * std::sqrt(b2) * std::sqrt(cc2) / (2.0 * cross) : 0.5 * pl.a;
    const int n = std::max(1, ceil_div(rho, c));
    if (n < 100000) {
      const std::size_t cnt = static_cast<std::size_t>(n + 1) * static_cast<std::size_t>(n + 2) / 2;
      if (cnt < pl.count) pl.scheme = Scheme::kBarycentric, pl.n = n, pl.count = cnt;
    }
    // Hexagonal lattice: pays off on large triangles (the band along the edges costs on thin ones).
    if (pl.H > 2 * c && pl.count > 16) {
      std::size_t cnt = 0;
      hex_points(pl, c, [&](const Eigen::Vector2d&) { ++cnt; });
      if (cnt < pl.count) pl.scheme = Scheme::kHex, pl.count = cnt;
    }
  }
  return pl;
}

template <typename Sink>
void emit(const TrianglePlan& pl, double c, Sink&& sink) {
  switch (pl.scheme) {
    case Scheme::kBarycentric: {
      const Eigen::Vector3d u = pl.B - pl.A, v = pl.C - pl.A;
      const int n = pl.n;
      for (int i = 0; i <= n; ++i)
        for (int j = 0; i + j <= n; ++j)
          sink(pl.A + (static_cast<double>(i) / n) * u + (static_cast<double>(j) / n) * v);
      return;
    }
    case Scheme::kHex:
      hex_points(pl, c, [&](const Eigen::Vector2d& q) { sink(pl.B + q.x() * pl.e1 + q.y() * pl.e2); });
      return;
    case Scheme::kRows:
      for (int i = 0; i <= pl.k; ++i) {
        const double t = pl.k > 0 ? static_cast<double>(i) / pl.k : 0.0;
        const Eigen::Vector3d P = pl.B + t * (pl.A - pl.B), Q = pl.C + t * (pl.A - pl.C);
        const int m = ceil_div((1 - t) * pl.a, pl.in_row);
        if (m == 0) {
          sink(P);
          continue;
        }
        for (int j = 0; j <= m; ++j) sink(P + (static_cast<double>(j) / m) * (Q - P));
      }
      return;
  }
}

bool triangle_ok(const TriangleMesh& mesh, std::size_t t) {
  const int n = static_cast<int>(mesh.vertices.size());
  for (int k = 0; k < 3; ++k) {
    const int i = mesh.triangles[t][k];
    if (i < 0 || i >= n || !mesh.vertices[i].allFinite()) return false;
  }
  return true;
}

}  // namespace

std::size_t count_surface_samples(const TriangleMesh& mesh, double spacing_m) {
  if (!(spacing_m > 0) || !std::isfinite(spacing_m)) return 0;
  const double c = kCoverFraction * spacing_m;
  std::size_t total = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!triangle_ok(mesh, t)) continue;
    total += plan_triangle(mesh.corner(t, 0), mesh.corner(t, 1), mesh.corner(t, 2), c).count;
  }
  return total;
}

PointCloud sample_surface(const TriangleMesh& mesh, double spacing_m) {
  PointCloud out;
  if (!(spacing_m > 0) || !std::isfinite(spacing_m)) return out;
  const double c = kCoverFraction * spacing_m;
  std::vector<TrianglePlan> plans;
  plans.reserve(mesh.triangles.size());
  std::size_t total = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    if (!triangle_ok(mesh, t)) continue;
    plans.push_back(plan_triangle(mesh.corner(t, 0), mesh.corner(t, 1), mesh.corner(t, 2), c));
    total += plans.back().count;
  }
  out.reserve(total);
  for (const TrianglePlan& pl : plans) emit(pl, c, [&](const Eigen::Vector3d& p) { out.push_back(p); });
  return out;
}

}  // namespace tn::map
