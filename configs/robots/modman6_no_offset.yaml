name: modman6_no_offset
description: "The six-dof arm of Fig. 3.4 with the axis offsets of the 2-dof modules removed (Fig. 2.11b, Table 2.4)"
source: "thesis section 2.3.3; modules 4ST are the 2ST modules with offset 0"
chain: "00010-41114-00212-42214-00512-43112-00101"
