// noisepaint/ply.h — PLY meshes (ascii, binary little- and big-endian): positions, triangles, uvs.
//
//   read_ply(data, size) -> PlyMesh    parses header and body; throws MeshError (reason; the
//                                      header line where it is one)
//
// Elements and properties may be of any PLY type and in any order; what is not used is skipped.
// Used: vertex x, y, z and a uv pair (s t, u v, texture_u texture_v or texture_s texture_t);
// face vertex_indices (or vertex_index), fanned from the first corner in file order, and face
// texcoord (a uv per corner: the uvs then belong to corners, not vertices); tristrips
// vertex_indices, where -1 restarts a strip and windings alternate (the repeated-index triangles
// strips use to join are left out).
// ------------------------------------------------------------------------------------------
#pragma once
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "obj.h"  // MeshError

namespace noisepaint {

struct PlyMesh {
    std::vector<double> positions;  // 3 per vertex
    std::vector<double> uvs;        // 2 per vertex (uv_per_corner false) or per fanned corner
    std::vector<int64_t> faces;     // 3 per triangle, 0-based
    bool uv_per_corner = false;     // face texcoord lists: uvs are 3 per triangle, in face order
    int64_t polygons = 0;           // faces with more than three corners (fanned)
    int64_t strips = 0;             // triangle strips decoded
};

namespace ply_detail {

enum class Type { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64, None };

inline Type type_of(const std::string& s) {
    if (s == "char" || s == "int8") return Type::Int8;
    if (s == "uchar" || s == "uint8") return Type::UInt8;
    if (s == "short" || s == "int16") return Type::Int16;
    if (s == "ushort" || s == "uint16") return Type::UInt16;
    if (s == "int" || s == "int32") return Type::Int32;
    if (s == "uint" || s == "uint32") return Type::UInt32;
    if (s == "float" || s == "float32") return Type::Float32;
    if (s == "double" || s == "float64") return Type::Float64;
    return Type::None;
}

inline int size_of(Type t) {
    switch (t) {
        case Type::Int8: case Type::UInt8: return 1;
        case Type::Int16: case Type::UInt16: return 2;
        case Type::Int32: case Type::UInt32: case Type::Float32: return 4;
        default: return 8;
    }
}

struct Property {
    std::string name;
    Type type = Type::None;        // the value, or a list's items
    Type count = Type::None;       // a list's count (None: not a list)
};

struct Element {
    std::string name;
    int64_t count = 0;
    std::vector<Property> props;
    int index(const char* n) const {
        for (size_t k = 0; k < props.size(); ++k)
            if (props[k].name == n) return static_cast<int>(k);
        return -1;
    }
};

// Reads values from the body in the file's encoding.
class Body {
  public:
    Body(const char* p, const char* end, int format) : p_(p), end_(end), format_(format) {}
    double value(Type t) {
        if (format_ == 0) return ascii();
        const int n = size_of(t);
        if (end_ - p_ < n) throw MeshError(0, "the file ends before its last element");
        unsigned char b[8];
        std::memcpy(b, p_, n);
        p_ += n;
        if (format_ == 2)
            for (int i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
        switch (t) {
            case Type::Int8: { int8_t v; std::memcpy(&v, b, 1); return v; }
            case Type::UInt8: return b[0];
            case Type::Int16: { int16_t v; std::memcpy(&v, b, 2); return v; }
            case Type::UInt16: { uint16_t v; std::memcpy(&v, b, 2); return v; }
            case Type::Int32: { int32_t v; std::memcpy(&v, b, 4); return v; }
            case Type::UInt32: { uint32_t v; std::memcpy(&v, b, 4); return v; }
            case Type::Float32: { float v; std::memcpy(&v, b, 4); return v; }
            default: { double v; std::memcpy(&v, b, 8); return v; }
        }
    }

  private:
    double ascii() {
        while (p_ < end_ && (obj_detail::blank(*p_) || *p_ == '\n')) ++p_;
        double v;
        if (!obj_detail::number(p_, end_, v)) {
            if (p_ >= end_) throw MeshError(0, "the file ends before its last element");
            throw MeshError(0, "the body holds something that is not a number");
        }
        return v;
    }
    const char* p_;
    const char* end_;
    int format_;  // 0 ascii, 1 binary little-endian, 2 binary big-endian
};

inline int64_t vertex_index(double v, int64_t nv) {
    if (!(v >= 0.0 && v < static_cast<double>(nv)) || v != static_cast<double>(static_cast<int64_t>(v)))
        throw MeshError(0, "face index " + std::to_string(static_cast<long long>(v)) + " is not one of the " +
                               std::to_string(nv) + " vertices (0-based)");
    return static_cast<int64_t>(v);
}

}  // namespace ply_detail

inline PlyMesh read_ply(const char* data, size_t size) {
    using namespace ply_detail;
    const char* p = data;
    const char* const end = data + size;
    // --- the header ---------------------------------------------------------------------------
    std::vector<Element> elements;
    int format = -1;
    int64_t line = 0;
    bool ended = false;
    while (p < end && !ended) {
        ++line;
        const char* eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
        if (!eol) throw MeshError(line, "the header does not end (no 'end_header' line)");
        std::string text(p, eol);
        p = eol + 1;
        if (!text.empty() && text.back() == '\r') text.pop_back();
        std::vector<std::string> w;
        for (size_t i = 0; i < text.size();) {
            while (i < text.size() && obj_detail::blank(text[i])) ++i;
            size_t j = i;
            while (j < text.size() && !obj_detail::blank(text[j])) ++j;
            if (j > i) w.emplace_back(text, i, j - i);
            i = j;
        }
        if (line == 1) {
            if (w.size() != 1 || w[0] != "ply") throw MeshError(1, "not a PLY file (the first line is not 'ply')");
            continue;
        }
        if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
        if (w[0] == "format") {
            if (w.size() < 2) throw MeshError(line, "a 'format' line needs an encoding");
            format = w[1] == "ascii" ? 0 : w[1] == "binary_little_endian" ? 1 : w[1] == "binary_big_endian" ? 2 : -2;
            if (format == -2) throw MeshError(line, "unknown PLY encoding '" + w[1] + "'");
        } else if (w[0] == "element") {
            if (w.size() != 3) throw MeshError(line, "an 'element' line needs a name and a count");
            Element e;
            e.name = w[1];
            try {
                e.count = std::stoll(w[2]);
            } catch (...) {
                throw MeshError(line, "the element count '" + w[2] + "' is not an integer");
            }
            if (e.count < 0) throw MeshError(line, "a negative element count");
            elements.push_back(e);
        } else if (w[0] == "property") {
            if (elements.empty()) throw MeshError(line, "a property before any element");
            Property pr;
            if (w.size() == 5 && w[1] == "list") {
                pr.count = type_of(w[2]);
                pr.type = type_of(w[3]);
                pr.name = w[4];
                if (pr.count == Type::None || pr.type == Type::None || pr.count == Type::Float32 ||
                    pr.count == Type::Float64)
                    throw MeshError(line, "a list property needs an integer count type and a known item type");
            } else if (w.size() == 3) {
                pr.type = type_of(w[1]);
                pr.name = w[2];
                if (pr.type == Type::None) throw MeshError(line, "unknown property type '" + w[1] + "'");
            } else {
                throw MeshError(line, "a 'property' line must be 'property TYPE NAME' or 'property list COUNT ITEM NAME'");
            }
            elements.back().props.push_back(pr);
        } else if (w[0] == "end_header") {
            ended = true;
        } else {
            throw MeshError(line, "unknown header line '" + w[0] + "'");
        }
    }
    if (!ended) throw MeshError(line, "the header does not end (no 'end_header' line)");
    if (format < 0) throw MeshError(0, "the header has no 'format' line");

    // --- the body: every element in turn ---------------------------------------------------------
    PlyMesh m;
    Body body(p, end, format);
    int64_t nv = -1;  // from the header: faces may come before the vertices
    for (const Element& e : elements)
        if (e.name == "vertex" && nv < 0) nv = e.count;
    if (nv < 0) throw MeshError(0, "the file has no vertex element");
    std::vector<double> vertex_uvs;
    std::vector<double> row;
    std::vector<int64_t> poly;
    for (const Element& e : elements) {
        const bool is_vertex = e.name == "vertex", is_face = e.name == "face", is_strip = e.name == "tristrips";
        int xi = -1, yi = -1, zi = -1, ui = -1, vi = -1, fi = -1, ti = -1;
        if (is_vertex) {
            xi = e.index("x");
            yi = e.index("y");
            zi = e.index("z");
            if (xi < 0 || yi < 0 || zi < 0) throw MeshError(0, "the vertex element has no x, y and z");
            static const char* pairs[4][2] = {{"s", "t"}, {"u", "v"}, {"texture_u", "texture_v"},
                                              {"texture_s", "texture_t"}};
            for (auto& pr : pairs)
                if (ui < 0 && e.index(pr[0]) >= 0 && e.index(pr[1]) >= 0) {
                    ui = e.index(pr[0]);
                    vi = e.index(pr[1]);
                }
            m.positions.reserve(static_cast<size_t>(3 * e.count));
        }
        if (is_face || is_strip) {
            fi = e.index("vertex_indices");
            if (fi < 0) fi = e.index("vertex_index");
            if (fi >= 0 && e.props[fi].count == Type::None) throw MeshError(0, e.name + " vertex_indices must be a list");
            if (is_face) ti = e.index("texcoord");
            if (ti >= 0 && e.props[ti].count == Type::None) throw MeshError(0, "face texcoord must be a list");
        }
        for (int64_t r = 0; r < e.count; ++r) {
            double x[3] = {0, 0, 0}, uv[2] = {0, 0};
            poly.clear();
            row.clear();
            for (size_t k = 0; k < e.props.size(); ++k) {
                const Property& pr = e.props[k];
                const int kk = static_cast<int>(k);
                if (pr.count == Type::None) {
                    const double v = body.value(pr.type);
                    if (kk == xi) x[0] = v;
                    else if (kk == yi) x[1] = v;
                    else if (kk == zi) x[2] = v;
                    else if (kk == ui) uv[0] = v;
                    else if (kk == vi) uv[1] = v;
                    continue;
                }
                const double cnt = body.value(pr.count);
                if (!(cnt >= 0.0) || cnt > 1e9) throw MeshError(0, "a list with a negative or huge count in " + e.name);
                const int64_t n = static_cast<int64_t>(cnt);
                if (kk == fi) {
                    for (int64_t j = 0; j < n; ++j) {
                        const double v = body.value(pr.type);
                        poly.push_back(is_strip && v == -1.0 ? -1 : vertex_index(v, nv));
                    }
                } else if (kk == ti) {
                    for (int64_t j = 0; j < n; ++j) row.push_back(body.value(pr.type));
                } else {
                    for (int64_t j = 0; j < n; ++j) body.value(pr.type);
                }
            }
            if (is_vertex) {
                m.positions.insert(m.positions.end(), x, x + 3);
                if (ui >= 0) vertex_uvs.insert(vertex_uvs.end(), uv, uv + 2);
            } else if (is_face && fi >= 0) {
                if (poly.size() < 3) throw MeshError(0, "a face needs 3 or more corners, got " + std::to_string(poly.size()));
                if (ti >= 0 && row.size() != 2 * poly.size())
                    throw MeshError(0, "a face's texcoord list must hold two numbers per corner");
                if (poly.size() > 3) ++m.polygons;
                for (size_t c = 1; c + 1 < poly.size(); ++c) {  // fan: polygons stay in file order
                    m.faces.insert(m.faces.end(), {poly[0], poly[c], poly[c + 1]});
                    if (ti >= 0)
                        for (size_t corner : {size_t(0), c, c + 1}) m.uvs.insert(m.uvs.end(), {row[2 * corner], row[2 * corner + 1]});
                }
            } else if (is_strip && fi >= 0) {
                // restart at -1; triangle i of a strip is (s[i], s[i+1], s[i+2]), every other one
                // turned so that all keep the strip's winding; repeated-index joins are dropped
                size_t start = 0;
                for (size_t j = 0; j <= poly.size(); ++j) {
                    if (j < poly.size() && poly[j] != -1) continue;
                    if (j - start >= 3) ++m.strips;
                    for (size_t i = start; i + 2 < j; ++i) {
                        int64_t a = poly[i], b = poly[i + 1], c = poly[i + 2];
                        if ((i - start) % 2 == 1) std::swap(a, b);
                        if (a != b && b != c && a != c) m.faces.insert(m.faces.end(), {a, b, c});
                    }
                    start = j + 1;
                }
            }
        }
    }
    if (m.faces.empty()) throw MeshError(0, "the file holds no faces");
    bool corner_uvs = false;
    for (const Element& e : elements)
        if (e.name == "face" && e.index("texcoord") >= 0) corner_uvs = true;
    if (corner_uvs && m.uvs.size() == m.faces.size() / 3 * 6) {
        m.uv_per_corner = true;
    } else {
        m.uvs = vertex_uvs;  // per vertex, or none
    }
    return m;
}

}  // namespace noisepaint
