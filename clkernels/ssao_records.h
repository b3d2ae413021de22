// The parameter record of ssao_main and ssao_thickness: PRM_N floats the host writes once
// per call into a small constant buffer (gpgpu_fx/effects/ssao.py reads these offsets
// from this file, so the layout is written once). Lengths are world units.
#ifndef GFX_SSAO_RECORDS_H
#define GFX_SSAO_RECORDS_H

// the sampling radius (the ray length times the fitted radius multiplier)
#define PRM_RADIUS 0
// the squared ray length: occluders farther than the ray length hide nothing
#define PRM_RAY2 1
// the largest screen radius in pixels (the clamp as z -> 0)
#define PRM_MAX_PX 2
// the article's intensity: occlusion scale
#define PRM_INTENSITY 3
// the article's scale per world unit: an occluder's thickness is divided by 1 + scale d
#define PRM_SCALE 4
// the article's bias: the sine of the elevation above the tangent plane a sample needs
#define PRM_BIAS 5
// step spacing: the k-th of STEPS steps sits at u ((1 - s) + s u), u = (k + jitter) / STEPS
#define PRM_SPACING 6
// final tone curve of the occlusion v: v + contrast v (1 - v)
#define PRM_CONTRAST 7
// offsets of the noise pattern (the seed)
#define PRM_SEED_X 8
#define PRM_SEED_Y 9
// thickness from curvature: factor, smallest thickness, that of flat surfaces, and the
// radius of curvature from which a surface counts as flat (world units)
#define PRM_THICK_K 10
#define PRM_THICK_MIN 11
#define PRM_THICK_MAX 12
#define PRM_THICK_FLAT 13
// on doubly convex surfaces: the chord's factor, and the radius of curvature both
// principal curvatures must stay below (world units)
#define PRM_CHORD_K 14
#define PRM_CHORD_R 15
// linking: consecutive occluders count as one surface where the depth midway between them
// is within this times the larger of their thicknesses of the line joining them (ssao_main)
#define PRM_LINK 16
// the largest thickness that tolerance takes (with the back-face buffer the flat thickness:
// an exact thickness as deep as the object would accept any pair; SOLID otherwise)
#define PRM_LINK_TMAX 17
// floats in the record
#define PRM_N 18

#endif
