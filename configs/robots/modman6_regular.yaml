name: modman6_regular
description: "ModMan six-dof topology 1 of Fig. 4.12 (regular: LinkA as the upper arm, LinkB as the forearm)"
source: "thesis Fig. 4.12 (the regular topology is the arm of Fig. 3.4)"
chain: "00010-21114-00212-22214-00512-23112-00101"
