// Eighth of a sphere (x, y, z >= 0) of radius R: the simple-cubic unit cell of
// Harthong et al. 2009 (about 1200 TET10 at the default level, refined toward
// the spherical surface where the contact planes touch).
//
// Parameters (gmsh -setnumber NAME VALUE):
//   R             radius, mm (default 5)
//   level         0 coarse, 1 default, 2 fine (element size x1.6, x1, x0.55)
//   size_surface  element size on the sphere, mm (<= 0: 0.110 R times the level factor)
//   size_core     element size at the centre, mm (<= 0: 0.277 R times the level factor)
//   size_pole     element size at the contact pole (0, 0, R), mm (<= 0, the default:
//                 no pole refinement); the size then grows as size_pole + pole_growth d
//   pole_growth   growth of the pole size with the distance d to the pole (default 0.25)
// Size field: h(r) = size_surface + (size_core - size_surface) (1 - r/R), r = |x|,
// and with size_pole > 0 the smaller of h and size_pole + pole_growth |x - (0, 0, R)|.
// Physical groups: sym_x, sym_y, sym_z (the planes x=0, y=0, z=0), surface, volume.
// Only gmsh >= 4.8 features are used.
SetFactory("OpenCASCADE");
DefineConstant[ R = 5, level = 1, size_surface = 0, size_core = 0, size_pole = 0, pole_growth = 0.25 ];
Sphere(1) = {0, 0, 0, R, 0, Pi/2, Pi/2};

e = 1e-6 * R;
sx() = Surface In BoundingBox{-e, -e, -e, e, R + e, R + e};
sy() = Surface In BoundingBox{-e, -e, -e, R + e, e, R + e};
sz() = Surface In BoundingBox{-e, -e, -e, R + e, R + e, e};
sph() = Abs(Boundary{ Volume{1}; });
sph() -= {sx(), sy(), sz()};
If (#sx() != 1 || #sy() != 1 || #sz() != 1 || #sph() != 1)
  Error("eighth_sphere.geo: expected one face per group, found %g %g %g %g", #sx(), #sy(), #sz(), #sph());
EndIf
Physical Surface("sym_x") = {sx()};
Physical Surface("sym_y") = {sy()};
Physical Surface("sym_z") = {sz()};
Physical Surface("surface") = {sph()};
Physical Volume("volume") = {1};

f = 1;
If (level == 0) f = 1.6; EndIf
If (level == 2) f = 0.55; EndIf
ss = size_surface; If (ss <= 0) ss = 0.110 * R * f; EndIf
sc = size_core; If (sc <= 0) sc = 0.277 * R * f; EndIf
Field[1] = MathEval;
Field[1].F = Sprintf("%.17g + (%.17g) * (1 - Sqrt(x*x + y*y + z*z) / %.17g)", ss, sc - ss, R);
If (size_pole > 0)
  Field[2] = MathEval;
  Field[2].F = Sprintf("%.17g + %.17g * Sqrt(x*x + y*y + (z - %.17g)*(z - %.17g))", size_pole, pole_growth, R, R);
  Field[3] = Min;
  Field[3].FieldsList = {1, 2};
  Background Field = 3;
Else
  Background Field = 1;
EndIf
Mesh.MeshSizeFromPoints = 0;
Mesh.MeshSizeFromCurvature = 0;
Mesh.MeshSizeExtendFromBoundary = 0;

// Second order with curved nodes on the sphere, optimised to stay valid.
Mesh.ElementOrder = 2;
Mesh.SecondOrderLinear = 0;
Mesh.HighOrderOptimize = 2;
// Gmsh's own optimiser on elements below quality 0.5 (Debian's gmsh has no Netgen).
Mesh.OptimizeThreshold = 0.5;
General.NumThreads = 1;
