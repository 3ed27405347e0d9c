name: modman6
description: "ModMan six-dof right arm of Fig. 3.4 (Base-LargeA-LinkA-MedB-LinkB-SmallA-Dummy)"
source: "thesis Fig. 3.4, connection string 00010-21114-00212-22214-00512-23112-00101"
chain: "00010-21114-00212-22214-00512-23112-00101"
