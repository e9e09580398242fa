<?xml version="1.0"?>
<!--
  F4PM-engine: one of the two engines of the literature F-4 point-mass model
  (Bryson, Desai, Hoffman 1969; data file /work/shared/data/f4-bryson-1969.json,
  sha256 37bc7576eb84692fb4ba714572f7ef7c7436ac4b4ad3850c594ca8fb1bb447ab).

  What it does (JSBSim 1.3 FGTurbine, dry only):
    thrust per engine = (T_max(M, h) / 2) * N2norm^2, N2norm -> lever in steady state
    fuel              = T / Isp (Isp = 1600 s), burnt by the aircraft's <system> "F4PM-fuel"
                        (F4PM.xml) through propulsion/tank[0]/external-flow-rate-pps from
                        this file's ideal-fuel-flow-pps, with no lag.

  Why not FGTurbine's own fuel: FGTurbine moves its fuel flow toward thrust * tsfc at no more
  than +1000 pph/s per engine (hard-coded in 1.3), so under a switching lever the tanks lost up
  to 74 % less than T / Isp. Its own burn is therefore made negligible:
    - tsfc = 0, so its fuel flow seeks 0 and sits on its idle floor at every lever: a constant
      that does not depend on thrust, so it has no lag to speak of;
    - the floor is IdleFF = milthrust^0.2 * 107 pph per engine. milthrust is set to 1e-15 lbf,
      so IdleFF = 0.107 pph = 2.97e-5 lb/s per engine (5.94e-5 lb/s for both, 0.0024 % of the
      2.515 lb/s cruise at 10 km, M 0.85). That floor is the whole fuel burnt at zero thrust.
    - the MilThrust table, which FGTurbine multiplies by milthrust, is scaled by the inverse:
      per-engine thrust [lbf] = 1e-15 * (5e17 * T_max[klbf, both engines]) = 500 * T_max.
  milthrust is used nowhere else in FGTurbine 1.3 except EPR = 1 + T / milthrust (huge, unused).

  Altitude: the table column variable is position/h-sl-ft (geometric altitude above sea
  level), not atmosphere/density-altitude, so JSBSim reproduces the table against the
  altitude the harness flies, independent of the atmosphere model.

  Idle thrust is zero (IdleThrust = 0). No afterburner (augmented 0, augmethod 0), so the
  whole lever range 0..1 is dry. Spool rates are constant (N2: 20 %/s both ways, range
  60..100 %, i.e. 2 s from idle to full).
-->
<turbine_engine name="F4PM-engine">
  <milthrust>     1e-15 </milthrust>
  <bypassratio>     0.0 </bypassratio>
  <!-- zero: FGTurbine's own (lagged) fuel flow stays on its tiny idle floor; the fuel is
       burnt by the F4PM-fuel system from ideal-fuel-flow-pps below -->
  <tsfc>
    <value> 0.0 </value>
  </tsfc>
  <idlen1>         30.0 </idlen1>
  <idlen2>         60.0 </idlen2>
  <maxn1>         100.0 </maxn1>
  <maxn2>         100.0 </maxn2>
  <augmented>         0 </augmented>
  <augmethod>         0 </augmethod>
  <injected>          0 </injected>

  <function name="N1SpoolUp">   <value> 35.0 </value> </function>
  <function name="N1SpoolDown"> <value> 35.0 </value> </function>
  <function name="N2SpoolUp">   <value> 20.0 </value> </function>
  <function name="N2SpoolDown"> <value> 20.0 </value> </function>

  <function name="IdleThrust">
    <value> 0.0 </value>
  </function>

  <function name="MilThrust">
   <description>T_max(M, h) of the data in thousands of lbf for both engines, times
     1000 / 2 / milthrust = 5e17</description>
   <product>
    <value> 5e17 </value>
    <table>
     <independentVar lookup="row">velocities/mach</independentVar>
     <independentVar lookup="column">position/h-sl-ft</independentVar>
     <tableData>
              0    5000   10000   15000   20000   25000   30000   40000   50000   70000
     0.0    24.2    24.0    20.3    17.3    14.5    12.2    10.2     5.7     3.4     0.1
     0.2    28.0    24.6    21.1    18.1    15.2    12.8    10.7     6.5     3.9     0.2
     0.4    28.3    25.2    21.9    18.7    15.9    13.4    11.2     7.3     4.4     0.4
     0.6    30.8    27.2    23.8    20.5    17.3    14.7    12.3     8.1     4.9     0.8
     0.8    34.5    30.3    26.6    23.2    19.8    16.8    14.1     9.4     5.6     1.1
     1.0    37.9    34.3    30.4    26.8    23.3    19.8    16.8    11.2     6.8     1.4
     1.2    36.1    38.0    34.9    31.3    27.3    23.6    20.1    13.4     8.3     1.7
     1.4    36.1    36.6    38.5    36.1    31.6    28.1    24.2    16.2    10.0     2.2
     1.6    36.1    35.2    42.1    38.7    35.7    32.0    28.1    19.3    11.9     2.9
     1.8    36.1    33.8    45.7    41.3    39.8    34.6    31.1    21.7    13.3     3.1
     </tableData>
    </table>
   </product>
  </function>

  <!-- This engine's fuel flow by the data, T / Isp in lb/s (lbf / s): the law the F4PM-fuel
       system of F4PM.xml drains tank 0 with. Post-function: it sees this step's thrust (the
       system reads it at the start of the next step). -->
  <function name="propulsion/engine[#]/ideal-fuel-flow-pps" type="post">
    <quotient>
      <property>propulsion/engine[#]/thrust-lbs</property>
      <value> 1600.0 </value>
    </quotient>
  </function>

</turbine_engine>
