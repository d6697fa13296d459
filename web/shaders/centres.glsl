// MSAA from colours shaded once per pixel (SuperResolutionPass, `centres`). SwiftShader, like a
// GPU without early depth test under MSAA, shades every fragment of an MSAA target, hidden ones too,
// so the SR maths ran once per layer of overdraw. Instead the scene is first shaded at each pixel's
// centre without MSAA (colour, and the surface there: uv, material, inverse depth); then the MSAA
// pass gives each fragment the colour of the centre that saw its surface, its own pixel's, else the
// 3x3 neighbour that fits best: the same material, a normal within centreNormalCos, and the inverse
// depth and uv that the fragment's plane predicts there within tolerance (inverse depth is affine in
// screen space over a plane).
// A fragment no centre saw takes the irradiance of the centre nearest its plane (whatever material,
// own first on a tie): behind its own centre's surface (HIDDEN)
// it is hidden there, or an edge's far side that no centre saw; else (SHADE) it is geometry thinner
// than a pixel or an atlas's seam, which only shading it again would get right. The MSAA pass does
// not: in SwiftShader the SR code's mere presence in its program, run or not, doubled the pass's
// cost (cornell 256x256: 46 -> 90 ms, Table 3's page), about what the forward pass costs.
// Where another centre stands in (all but CENTRE_OWN), the fragment's colour is its own material,
// one filtered texture lookup, lit by that centre's irradiance: texture changes within a pixel,
// irradiance hardly.
// NumPy twin: backend/srssis/twin/centres.py (resolve).
uniform sampler2D centreColour;
uniform sampler2D centreIrradiance; // what the colour's irradiance was: lights the fragment's own material where another centre stands in
uniform sampler2D centreSurface;    // (uv, surfaceKey, inverse view depth); 0 where nothing was drawn
uniform float centreDepthTolerance; // share of the fragment's inverse depth
uniform float centreSlopeTolerance; // times the inverse depth's change over one pixel (x + y), for curved surfaces
uniform float centreUvTolerance;    // times the uv's change over one pixel (the larger axis)
uniform float centreNormalCos;      // the least dot product of the centre's normal and the fragment's

const int CENTRE_OWN = 0;
const int CENTRE_NEIGHBOUR = 1;
const int CENTRE_HIDDEN = 2;
const int CENTRE_SHADE = 3;
// the search's order: edge-adjacent before diagonal (the twin's NEIGHBOURS)
const ivec2 NEIGHBOURS[8] = ivec2[8](ivec2(1, 0), ivec2(-1, 0), ivec2(0, 1), ivec2(0, -1), ivec2(1, 1), ivec2(-1, 1), ivec2(1, -1), ivec2(-1, -1));

// The material (index + 1, mod 256) and the octahedral normal in 8 bits per axis, as one float:
// an integer below 2^24, exact (twin: surface_key).
float surfaceKey(float id, vec3 n) {
  vec2 q = floor((octEncode(n) * 0.5 + 0.5) * 255.0 + 0.5);
  return mod(id, 256.0) * 65536.0 + q.x * 256.0 + q.y;
}

// Whether a centre's key is the fragment's material with a normal within centreNormalCos of its.
bool keyAgrees(float key, float id, vec3 n) {
  float material = floor(key / 65536.0), rest = key - material * 65536.0;
  vec2 q = vec2(floor(rest / 256.0), rest - floor(rest / 256.0) * 256.0);
  return material == mod(id, 256.0) && dot(octDecode(q / 255.0 * 2.0 - 1.0), n) >= centreNormalCos;
}

// What the fragment knows of its surface at its pixel's centre, and how it changes per pixel.
struct Surface {
  float inv;
  vec2 dinv;
  vec2 uv;
  vec2 duvx;
  vec2 duvy;
  float id;
  vec3 n;
  float depthTolerance;
  float uvTolerance;
};

Surface fragmentSurface(float inv, vec2 dinv, vec2 uv, vec2 duvx, vec2 duvy, float id, vec3 n) {
  vec2 duv = max(abs(duvx), abs(duvy));
  return Surface(inv, dinv, uv, duvx, duvy, id, n,
                 centreDepthTolerance * inv + centreSlopeTolerance * (abs(dinv.x) + abs(dinv.y)),
                 centreUvTolerance * max(duv.x, duv.y) + 1e-7);
}

// For the centre at p + o, from one fetch: (how far it is from the fragment's surface as its plane
// predicts it there, in tolerances, the larger of depth and uv: 2 for nothing, another material or
// normal; how far it lies from the fragment's plane in inverse depth, whatever its material: 1e30
// for nothing). Outside the image, nothing.
vec2 centreMisses(ivec2 p, ivec2 o, Surface f) {
  ivec2 q = p + o;
  if (any(lessThan(q, ivec2(0))) || any(greaterThanEqual(q, textureSize(centreSurface, 0)))) return vec2(2.0, 1e30);
  vec4 s = texelFetch(centreSurface, q, 0);
  if (!(s.w > 0.0)) return vec2(2.0, 1e30);
  vec2 d = vec2(o);
  float depth = abs(s.w - (f.inv + dot(d, f.dinv)));
  vec2 uv = abs(s.xy - (f.uv + d.x * f.duvx + d.y * f.duvy));
  float miss = keyAgrees(s.z, f.id, f.n) ? max(depth / f.depthTolerance, max(uv.x, uv.y) / f.uvTolerance) : 2.0;
  return vec2(miss, depth);
}

// How the fragment at pixel p takes its colour; `chosen`: the centre whose colour it takes (p
// itself when none), `light`: the centre whose irradiance lights it where it is not its own
// (chosen, or for a fragment no centre saw the one nearest its plane, whatever its material).
int resolveCentre(ivec2 p, Surface f, out ivec2 chosen, out ivec2 light) {
  chosen = p;
  light = p;
  vec2 own = centreMisses(p, ivec2(0), f);
  bool ownSaw = own.x <= 1.0;
  float best = 1.0, nearest = own.y;
  bool found = false;
  for (int k = 0; k < (ownSaw ? 0 : 8); k++) { // a loop, which a GPU that skips idle lanes skips where every own centre saw its fragment (SwiftShader ran a one-turn loop masked)
    vec2 miss = centreMisses(p, NEIGHBOURS[k], f);
    if (found ? miss.x < best : miss.x <= best) { // ties: the first in NEIGHBOURS
      best = miss.x;
      chosen = p + NEIGHBOURS[k];
      found = true;
    }
    if (miss.y < nearest) {
      nearest = miss.y;
      light = p + NEIGHBOURS[k];
    }
  }
  if (ownSaw || found) light = chosen;
  if (ownSaw) return CENTRE_OWN;
  if (found) return CENTRE_NEIGHBOUR;
  float seen = texelFetch(centreSurface, p, 0).w;
  return seen > 0.0 && f.inv < seen - f.depthTolerance ? CENTRE_HIDDEN : CENTRE_SHADE;
}
