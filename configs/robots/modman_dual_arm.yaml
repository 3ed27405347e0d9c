name: modman_dual_arm
description: "Dual arm on the Torso (Fig. 2.8c): two six-dof arms on the left (+y) and right (-y) shoulders"
source: "thesis section 2.2.2 / Fig. 2.8c; a tree robot is given as chains sharing Base and Torso"
chains:
  - "00010-00311-21114-00212-22214-00512-23112-00101"
  - "00010-00321-21114-00212-22214-00512-23112-00101"
