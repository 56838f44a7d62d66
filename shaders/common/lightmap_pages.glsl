// How the lightmap passes address a texel of the page images. LM_ARRAY is defined when
// the lightmap has more than one page: the images are then 2D arrays (a layer a page),
// otherwise plain 2D images.
#ifndef HIMALAYA_LIGHTMAP_PAGES_GLSL
#define HIMALAYA_LIGHTMAP_PAGES_GLSL

#ifdef LM_ARRAY
#define LM_TEXEL(p, page) ivec3(p, page)
#define LM_IMAGE image2DArray
#else
#define LM_TEXEL(p, page) (p)
#define LM_IMAGE image2D
#endif

#endif
