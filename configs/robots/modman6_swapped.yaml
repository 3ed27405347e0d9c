name: modman6_swapped
description: "ModMan six-dof topology 2 of Fig. 4.12: links 2 and 5 swapped (LinkB as the upper arm, LinkA as the forearm)"
source: "thesis Fig. 4.12"
chain: "00010-21114-00512-22214-00212-23112-00101"
