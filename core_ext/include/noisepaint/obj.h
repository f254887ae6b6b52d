// noisepaint/obj.h — Wavefront OBJ meshes: positions, triangles, uvs and uv triangles.
//
//   read_obj(data, size) -> ObjMesh    parses the text; throws MeshError (1-based line, reason)
//
// Faces keep the file's order: a polygon is fanned from its first corner, in place, so per-face
// data of the file still lines up. uvs keep their own indices (seams stay seams). Negative indices
// count back from the last element defined before the face. 'v' needs three coordinates (a fourth
// is ignored), 'vt' one or two; normals, groups, objects, materials, smoothing, lines and points
// are skipped. A line ending in '\' continues on the next (long faces of some exporters); errors
// name the line a statement starts on. Faces that give uv indices and faces that do not may mix:
// uv_complete says whether every face gave them (without it the uvs are unusable).
// ------------------------------------------------------------------------------------------
#pragma once
#include <charconv>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace noisepaint {

// A mesh file that cannot be read: where (1-based line, 0 when not tied to one) and why.
struct MeshError : std::runtime_error {
    int64_t line;
    MeshError(int64_t l, const std::string& what) : std::runtime_error(what), line(l) {}
};

struct ObjMesh {
    std::vector<double> positions;  // 3 per vertex
    std::vector<double> uvs;        // 2 per 'vt'
    std::vector<int64_t> faces;     // 3 per triangle, 0-based
    std::vector<int64_t> uv_faces;  // 3 per triangle, 0-based (-1 where the face gave none)
    bool uv_complete = true;        // every face gave uv indices
    int64_t polygons = 0;           // faces with more than three corners (fanned)
};

namespace obj_detail {

inline bool blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }

// Where a line [s, eol) that is not a comment ends in a continuation backslash (blanks after it
// allowed), or nullptr.
inline const char* continuation(const char* s, const char* eol) {
    while (s < eol && blank(*s)) ++s;
    if (s >= eol || *s == '#') return nullptr;
    const char* e = eol;
    while (e > s && blank(e[-1])) --e;
    return e > s && e[-1] == '\\' ? e - 1 : nullptr;
}

// A number at p (a leading '+' allowed, as Python's float and int take it); advances p.
template <class T>
inline bool number(const char*& p, const char* end, T& out) {
    while (p < end && blank(*p)) ++p;
    const char* q = p;
    if (q < end && *q == '+') ++q;
    const auto res = std::from_chars(q, end, out);
    if (res.ec != std::errc() || res.ptr == q) return false;
    p = res.ptr;
    return true;
}

}  // namespace obj_detail

inline ObjMesh read_obj(const char* data, size_t size) {
    using namespace obj_detail;
    ObjMesh m;
    const char* p = data;
    const char* const end = data + size;
    int64_t line = 0, nv = 0, nt = 0;
    // corners past the 'v' / 'vt' lines read so far, as (line, 1-based index): a later line may
    // still define them, so they are judged at the end (empty for a file in the usual order)
    std::vector<std::pair<int64_t, int64_t>> ahead_v, ahead_t;
    std::vector<int64_t> vi, ti;
    std::string joined;  // a statement continued over several lines, joined with blanks
    const auto next_line = [&](const char*& s, const char*& eol) {
        eol = static_cast<const char*>(std::memchr(p, '\n', static_cast<size_t>(end - p)));
        if (!eol) eol = end;
        s = p;
        p = eol + 1;
    };
    while (p < end) {
        const int64_t at = ++line;  // where the statement starts
        const char* s;
        const char* eol;
        next_line(s, eol);
        if (const char* cut = continuation(s, eol)) {
            joined.assign(s, cut);
            while (cut && p < end) {
                ++line;
                next_line(s, eol);
                cut = continuation(s, eol);
                joined.push_back(' ');
                joined.append(s, cut ? cut : eol);
            }
            s = joined.data();
            eol = s + joined.size();
        }
        while (s < eol && blank(*s)) ++s;
        if (s >= eol || *s == '#') continue;
        const char* k = s;
        while (s < eol && !blank(*s)) ++s;
        const size_t klen = static_cast<size_t>(s - k);
        const auto fail = [&](const std::string& why) {
            throw MeshError(at, why);
        };
        if (klen == 1 && k[0] == 'v') {
            double x[3];
            for (double& c : x)
                if (!number(s, eol, c)) fail("a 'v' line needs three numbers");
            m.positions.insert(m.positions.end(), x, x + 3);
            ++nv;
        } else if (klen == 2 && k[0] == 'v' && k[1] == 't') {
            double u = 0.0, v = 0.0;
            if (!number(s, eol, u)) fail("a 'vt' line needs a number");
            const char* save = s;
            if (!number(s, eol, v)) {
                v = 0.0;
                s = save;
            }
            m.uvs.push_back(u);
            m.uvs.push_back(v);
            ++nt;
        } else if (klen == 1 && k[0] == 'f') {
            vi.clear();
            ti.clear();
            bool all_uv = true;
            while (true) {
                while (s < eol && blank(*s)) ++s;
                if (s >= eol || *s == '#') break;
                int64_t a = 0;
                if (!number(s, eol, a) || a == 0) fail("a face corner must start with a vertex index (1-based)");
                if (a < 0) {
                    if (-a > nv) fail("vertex index " + std::to_string(a) + " counts back past the first 'v' line");
                    a += nv;
                } else {
                    a -= 1;
                    if (a >= nv) ahead_v.emplace_back(at, a + 1);
                }
                vi.push_back(a);
                int64_t t = -1;
                if (s < eol && *s == '/') {
                    ++s;
                    if (s < eol && *s != '/' && !blank(*s)) {
                        if (!number(s, eol, t) || t == 0) fail("a uv index (after the first '/') must be a 1-based integer");
                        if (t < 0) {
                            if (-t > nt) fail("uv index " + std::to_string(t) + " counts back past the first 'vt' line");
                            t += nt;
                        } else {
                            t -= 1;
                            if (t >= nt) ahead_t.emplace_back(at, t + 1);
                        }
                    }
                    if (s < eol && *s == '/') {  // a normal index: skipped
                        ++s;
                        int64_t ignored;
                        if (s < eol && !blank(*s) && !number(s, eol, ignored))
                            fail("a normal index (after the second '/') must be an integer");
                    }
                }
                if (s < eol && !blank(*s)) fail(std::string("unexpected '") + *s + "' in a face corner");
                all_uv = all_uv && t >= 0;
                ti.push_back(t);
            }
            if (vi.size() < 3) fail("a face needs 3 or more corners, got " + std::to_string(vi.size()));
            if (!all_uv) m.uv_complete = false;
            if (vi.size() > 3) ++m.polygons;
            for (size_t c = 1; c + 1 < vi.size(); ++c) {  // fan: polygons stay in file order
                m.faces.insert(m.faces.end(), {vi[0], vi[c], vi[c + 1]});
                m.uv_faces.insert(m.uv_faces.end(), {ti[0], ti[c], ti[c + 1]});
            }
        }
    }
    if (m.faces.empty()) throw MeshError(0, "the file holds no faces");
    for (const auto& [at, index] : ahead_v)
        if (index > nv)
            throw MeshError(at, "vertex index " + std::to_string(index) + " is past the last of the " +
                                    std::to_string(nv) + " 'v' lines");
    if (m.uv_complete)
        for (const auto& [at, index] : ahead_t)
            if (index > nt)
                throw MeshError(at, "uv index " + std::to_string(index) + " is past the last of the " +
                                        std::to_string(nt) + " 'vt' lines");
    return m;
}

}  // namespace noisepaint
