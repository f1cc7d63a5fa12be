# Units used by the blocks' model.yaml files, with their SI base-unit exponents (FMI 2.0 sec. 2.2.2).
# Every unit a variable declares must be listed here; the generator writes the ones a block uses
# into its modelDescription.xml <UnitDefinitions>. Optional `factor`/`offset`: value in the base
# units = factor * value + offset. Optional `display`: display units, shown value = factor * value + offset.
"1":      {}
kg:       {kg: 1}
m:        {m: 1, display: [{name: mm, factor: 1000.0}, {name: cm, factor: 100.0}]}
s:        {s: 1}
A:        {A: 1}
K:        {K: 1}
rad:      {rad: 1, display: [{name: deg, factor: 57.29577951308232}]}
Hz:       {s: -1}
m/s:      {m: 1, s: -1, display: [{name: km/h, factor: 3.6}]}
m/s2:     {m: 1, s: -2}
m2:       {m: 2}
1/m:      {m: -1}
rad/m:    {rad: 1, m: -1}
rad/s:    {rad: 1, s: -1, display: [{name: rpm, factor: 9.549296585513721}]}
rad/s2:   {rad: 1, s: -2}
N:        {kg: 1, m: 1, s: -2, display: [{name: kN, factor: 0.001}]}
N/m:      {kg: 1, s: -2, display: [{name: N/mm, factor: 0.001}, {name: kN/m, factor: 0.001}]}
N.s/m:    {kg: 1, s: -1}
N.m:      {kg: 1, m: 2, s: -2}
N.m/A:    {kg: 1, m: 2, s: -2, A: -1}
N/A:      {kg: 1, m: 1, s: -2, A: -1}
kg.m2:    {kg: 1, m: 2}
W:        {kg: 1, m: 2, s: -3}
J:        {kg: 1, m: 2, s: -2}
V:        {kg: 1, m: 2, s: -3, A: -1}
Ohm:      {kg: 1, m: 2, s: -3, A: -2}
H:        {kg: 1, m: 2, s: -2, A: -2}
H/rad:    {kg: 1, m: 2, s: -2, A: -2, rad: -1}
Wb:       {kg: 1, m: 2, s: -2, A: -1}
V.s/rad:  {kg: 1, m: 2, s: -2, A: -1, rad: -1}
m3:       {m: 3}
m3/rad:   {m: 3, rad: -1}
