// fdemtm example: a granite plate 20 mm x 10 mm with a hole of radius 2.5 mm, in METRES
// (fdemtm reads coordinates as metres). Mesh with:
//     gmsh -2 cases/gmsh_plate.geo -o cases/gmsh_plate.msh
// Gmsh writes MSH 4.1 by default; fdemtm reads only 4.1 (ASCII or binary).
h = 1.25e-3;           // element size (m)
W = 0.02; H = 0.01; R = 0.0025;
Point(1) = {0, 0, 0, h};
Point(2) = {W, 0, 0, h};
Point(3) = {W, H, 0, h};
Point(4) = {0, H, 0, h};
Point(5) = {W / 2, H / 2, 0, h};          // hole centre
Point(6) = {W / 2 + R, H / 2, 0, h};
Point(7) = {W / 2, H / 2 + R, 0, h};
Point(8) = {W / 2 - R, H / 2, 0, h};
Point(9) = {W / 2, H / 2 - R, 0, h};
Line(1) = {1, 2};
Line(2) = {2, 3};
Line(3) = {3, 4};
Line(4) = {4, 1};
Circle(5) = {6, 5, 7};
Circle(6) = {7, 5, 8};
Circle(7) = {8, 5, 9};
Circle(8) = {9, 5, 6};
Curve Loop(1) = {1, 2, 3, 4};
Curve Loop(2) = {5, 6, 7, 8};
Plane Surface(1) = {1, 2};
// physical curves become the boundary names of the case file, physical surfaces its regions
Physical Curve("bottom") = {1};
Physical Curve("right") = {2};
Physical Curve("top") = {3};
Physical Curve("left") = {4};
Physical Curve("hole") = {5, 6, 7, 8};
Physical Surface("granite") = {1};
