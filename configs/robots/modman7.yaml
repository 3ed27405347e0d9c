name: modman7
description: "ModMan seven-dof arm of Fig. 3.6b: the six-dof arm with the 1-dof module connected at its end"
source: "thesis section 3.5.2 / Fig. 3.6b (the 1-dof module between SmallA and the end module)"
chain: "00010-21114-00212-22214-00512-23112-11111-00101"
