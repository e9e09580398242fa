<?xml version="1.0"?>
<?xml-stylesheet type="text/xsl" href="http://jsbsim.sourceforge.net/JSBSim.xsl"?>
<fdm_config name="F4PM" version="2.0" release="ALPHA"
   xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
   xsi:noNamespaceSchemaLocation="http://jsbsim.sourceforge.net/JSBSim.xsd">

 <fileheader>
  <author> cruise-dash validation harness team </author>
  <filecreationdate>2025-01-01</filecreationdate>
  <version> 1.0 </version>
  <description> The literature F-4 point-mass model (Bryson, Desai, Hoffman 1969) as a
    JSBSim aircraft: data aerodynamics and thrust, fuel = T / Isp drained by the F4PM-fuel system. </description>
  <note>
    Data: /work/shared/data/f4-bryson-1969.json
    (sha256 37bc7576eb84692fb4ba714572f7ef7c7436ac4b4ad3850c594ca8fb1bb447ab).
    Geometry, inertias, CG, gear and FCS layout taken from JSBSim's F4N (Aeromatic).
    Moment derivatives (pitch, roll, yaw) are synthetic, chosen for a well-damped short
    period (zeta >= 0.7 over 0-17 km, M 0.4-1.8) and stable lateral modes; they are not
    F-4 data. See README.md for measured facts.
  </note>
 </fileheader>

 <metrics>
   <wingarea  unit="FT2">  530.00 </wingarea>
   <wingspan  unit="FT" >   38.40 </wingspan>
   <wing_incidence>          0.00 </wing_incidence>
   <chord     unit="FT" >   13.80 </chord>
   <htailarea unit="FT2">  106.00 </htailarea>
   <htailarm  unit="FT" >   25.20 </htailarm>
   <vtailarea unit="FT2">   95.40 </vtailarea>
   <vtailarm  unit="FT" >   25.20 </vtailarm>
   <!-- Aero reference point at the CG (the F4N has z = -10 in, which would make drag
        pitch the aircraft); the model's moments are exactly the Cm terms below. -->
   <location name="AERORP" unit="IN">
     <x>   0.0 </x>
     <y>   0.0 </y>
     <z>   0.0 </z>
   </location>
   <location name="EYEPOINT" unit="IN">
     <x> 151.20 </x>
     <y>   0.00 </y>
     <z>  38.00 </z>
   </location>
   <location name="VRP" unit="IN">
     <x>0</x>
     <y>0</y>
     <z>0</z>
   </location>
 </metrics>

 <mass_balance>
   <ixx unit="SLUG*FT2">     35698 </ixx>
   <iyy unit="SLUG*FT2">    132077 </iyy>
   <izz unit="SLUG*FT2">    124386 </izz>
   <ixy unit="SLUG*FT2">         0 </ixy>
   <ixz unit="SLUG*FT2">         0 </ixz>
   <iyz unit="SLUG*FT2">         0 </iyz>
   <emptywt unit="LBS" >     28000 </emptywt>
   <location name="CG" unit="IN">
     <x> 0 </x>
     <y> 0 </y>
     <z> 0 </z>
   </location>
 </mass_balance>

 <!-- No contacts: the point mass never touches the ground, and a contact costs JSBSim its
      height above the terrain at every step even retracted (13 % of a cruise step with the F4N's
      three). -->
 <ground_reactions/>

 <propulsion>

   <!-- Two identical engines, thrust along body x on the CG line (z = 0), symmetric
        in y, zero installation angle: no pitching moment from thrust. -->
   <engine file="F4PM-engine">
    <feed>0</feed>
    <thruster file="direct">
     <location unit="IN">
       <x> 190 </x>
       <y> -20.00 </y>
       <z>   0.00 </z>
     </location>
     <orient unit="DEG">
       <pitch> 0.00 </pitch>
       <roll>  0.00 </roll>
       <yaw>   0.00 </yaw>
     </orient>
    </thruster>
   </engine>

   <engine file="F4PM-engine">
    <feed>0</feed>
    <thruster file="direct">
     <location unit="IN">
       <x> 190 </x>
       <y>  20.00 </y>
       <z>   0.00 </z>
     </location>
     <orient unit="DEG">
       <pitch> 0.00 </pitch>
       <roll>  0.00 </roll>
       <yaw>   0.00 </yaw>
     </orient>
    </thruster>
   </engine>

   <!-- Internal fuel at the CG, so the CG does not move as fuel burns. -->
   <tank type="FUEL" number="0">
     <location unit="IN">
       <x> 0 </x>
       <y> 0 </y>
       <z> 0 </z>
     </location>
     <capacity unit="LBS"> 13160.00 </capacity>
     <contents unit="LBS"> 13000.00 </contents>
   </tank>

 </propulsion>

 <!-- Fuel = thrust / Isp, with no lag (README "Fuel").  FGTurbine's own fuel flow trails
      thrust at +1000 pph/s per engine, so the engines burn (almost) nothing themselves (tsfc 0,
      idle floor 5.9e-5 lb/s for both) and this system drains tank 0 at the data's rate,
      sum over engines of thrust-lbs / 1600 s (ideal-fuel-flow-pps, lbf / s = lb/s of fuel).
      Systems run before propulsion in each JSBSim step, so the drain of step k is the thrust of
      step k-1: a one-step (1/120 s) shift, not a lag.  FGTank::Calculate applies the external
      flow every step (negative = drain, lb/s times the step), and the harness's refill only
      resets the contents, so the tank loss the harness counts includes this drain. -->
 <system name="F4PM-fuel">
  <channel name="Fuel burn T/Isp">
   <fcs_function name="systems/fuel/burn-pps">
     <description>Fuel burn of both engines by the data, lb/s (positive).</description>
     <function>
       <sum>
         <property>propulsion/engine[0]/ideal-fuel-flow-pps</property>
         <property>propulsion/engine[1]/ideal-fuel-flow-pps</property>
       </sum>
     </function>
   </fcs_function>
   <pure_gain name="systems/fuel/tank0-external-flow-pps">
     <description>JSBSim's tank convention: external flow is positive into the tank.</description>
     <input>systems/fuel/burn-pps</input>
     <gain> -1.0 </gain>
     <output>propulsion/tank[0]/external-flow-rate-pps</output>
   </pure_gain>
  </channel>
 </system>

 <flight_control name="F4PM-FCS">

  <channel name="Pitch">
   <summer name="Pitch Trim Sum">
      <input>fcs/elevator-cmd-norm</input>
      <input>fcs/pitch-trim-cmd-norm</input>
      <clipto>
        <min> -1 </min>
        <max>  1 </max>
      </clipto>
   </summer>
   <aerosurface_scale name="Elevator Control">
      <input>fcs/pitch-trim-sum</input>
      <range>
        <min> -0.35 </min>
        <max>  0.35 </max>
      </range>
      <output>fcs/elevator-pos-rad</output>
   </aerosurface_scale>
   <aerosurface_scale name="elevator normalized">
      <input>fcs/elevator-pos-rad</input>
      <domain>
        <min>-0.35</min>
        <max> 0.35</max>
      </domain>
      <range>
        <min>-1</min>
        <max> 1</max>
      </range>
      <output>fcs/elevator-pos-norm</output>
   </aerosurface_scale>
  </channel>

  <channel name="Roll">
   <summer name="Roll Trim Sum">
      <input>fcs/aileron-cmd-norm</input>
      <input>fcs/roll-trim-cmd-norm</input>
      <clipto>
        <min> -1 </min>
        <max>  1 </max>
      </clipto>
   </summer>
   <aerosurface_scale name="Left Aileron Control">
      <input>fcs/roll-trim-sum</input>
      <range>
        <min> -0.35 </min>
        <max>  0.35 </max>
      </range>
      <output>fcs/left-aileron-pos-rad</output>
   </aerosurface_scale>
   <aerosurface_scale name="Right Aileron Control">
      <input>fcs/roll-trim-sum</input>
      <range>
        <min> -0.35 </min>
        <max>  0.35 </max>
      </range>
      <output>fcs/right-aileron-pos-rad</output>
   </aerosurface_scale>
  </channel>

  <channel name="Yaw">
   <summer name="Rudder Command Sum">
      <input>fcs/rudder-cmd-norm</input>
      <input>fcs/yaw-trim-cmd-norm</input>
      <clipto>
        <min> -1.0 </min>
        <max>  1.0 </max>
      </clipto>
   </summer>
   <aerosurface_scale name="Rudder Control">
      <input>fcs/rudder-command-sum</input>
      <domain>
        <min>-1.0</min>
        <max> 1.0</max>
      </domain>
      <range>
        <min> -0.25 </min>
        <max>  0.25 </max>
      </range>
      <output>fcs/rudder-pos-rad</output>
   </aerosurface_scale>
  </channel>

  <channel name="Landing Gear">
   <kinematic name="Gear Control">
     <input>gear/gear-cmd-norm</input>
     <traverse>
       <setting>
          <position> 0 </position>
          <time>     0 </time>
       </setting>
       <setting>
          <position> 1 </position>
          <time>     5 </time>
       </setting>
     </traverse>
     <output>gear/gear-pos-norm</output>
   </kinematic>
  </channel>

 </flight_control>

 <aerodynamics>

  <!-- LIFT and DRAG are wind axes. Exactly the data model:
         CL = CLalpha(M) * alpha
         CD = CD0(M) + eta(M) * CLalpha(M) * alpha^2
       tables linear in Mach on the data's breakpoints (clamped outside 0..1.8), no other
       lift or drag term: no elevator, gear, speed-brake, sideslip or Mach-bump term. -->
  <axis name="LIFT">
    <function name="aero/coefficient/CLalpha">
       <description>CL = CLalpha(M) * alpha (data, linear in alpha, no stall)</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/alpha-rad</property>
          <table>
            <independentVar lookup="row">velocities/mach</independentVar>
            <tableData>
              0.0   3.440
              0.4   3.440
              0.8   3.440
              0.9   3.580
              1.0   4.440
              1.2   3.440
              1.4   3.010
              1.6   2.860
              1.8   2.440
            </tableData>
          </table>
       </product>
    </function>
  </axis>

  <axis name="DRAG">
    <function name="aero/coefficient/CD0">
       <description>CD0(M) (data)</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <table>
            <independentVar lookup="row">velocities/mach</independentVar>
            <tableData>
              0.0   0.013
              0.4   0.013
              0.8   0.013
              0.9   0.014
              1.0   0.031
              1.2   0.041
              1.4   0.039
              1.6   0.036
              1.8   0.035
            </tableData>
          </table>
       </product>
    </function>
    <function name="aero/coefficient/CDi">
       <description>eta(M) * CLalpha(M) * alpha^2 (data)</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/alpha-rad</property>
          <property>aero/alpha-rad</property>
          <table>
            <independentVar lookup="row">velocities/mach</independentVar>
            <tableData>
              0.0   0.540
              0.4   0.540
              0.8   0.540
              0.9   0.750
              1.0   0.790
              1.2   0.780
              1.4   0.890
              1.6   0.930
              1.8   0.930
            </tableData>
          </table>
          <table>
            <independentVar lookup="row">velocities/mach</independentVar>
            <tableData>
              0.0   3.440
              0.4   3.440
              0.8   3.440
              0.9   3.580
              1.0   4.440
              1.2   3.440
              1.4   3.010
              1.6   2.860
              1.8   2.440
            </tableData>
          </table>
       </product>
    </function>
  </axis>

  <axis name="SIDE">
    <function name="aero/coefficient/CYb">
       <description>Side force due to beta</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>aero/beta-rad</property>
          <value> -1.0 </value>
       </product>
    </function>
  </axis>

  <axis name="ROLL">
    <function name="aero/coefficient/Clb">
       <description>Roll moment due to beta (dihedral)</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/beta-rad</property>
          <value> -0.08 </value>
       </product>
    </function>
    <function name="aero/coefficient/Clp">
       <description>Roll damping</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/p-aero-rad_sec</property>
          <value> -0.4 </value>
       </product>
    </function>
    <function name="aero/coefficient/Clr">
       <description>Roll moment due to yaw rate</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/r-aero-rad_sec</property>
          <value> 0.06 </value>
       </product>
    </function>
    <function name="aero/coefficient/Clda">
       <description>Roll moment due to aileron</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/left-aileron-pos-rad</property>
          <value> 0.08 </value>
       </product>
    </function>
    <function name="aero/coefficient/Cldr">
       <description>Roll moment due to rudder</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/rudder-pos-rad</property>
          <value> 0.005 </value>
       </product>
    </function>
  </axis>

  <!-- Moments about the CG (AERORP = CG). Elevator acts on pitching moment only. -->
  <axis name="PITCH">
    <function name="aero/coefficient/Cmalpha">
       <description>Static stability</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>aero/alpha-rad</property>
          <value> -0.3 </value>
       </product>
    </function>
    <function name="aero/coefficient/Cmde">
       <description>Elevator power</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>fcs/elevator-pos-rad</property>
          <value> -0.6 </value>
       </product>
    </function>
    <function name="aero/coefficient/Cmq">
       <description>Pitch damping</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>aero/ci2vel</property>
          <property>velocities/q-aero-rad_sec</property>
          <value> -30.0 </value>
       </product>
    </function>
    <function name="aero/coefficient/Cmadot">
       <description>Pitch moment due to alpha rate</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/cbarw-ft</property>
          <property>aero/ci2vel</property>
          <property>aero/alphadot-rad_sec</property>
          <value> -10.0 </value>
       </product>
    </function>
  </axis>

  <axis name="YAW">
    <function name="aero/coefficient/Cnb">
       <description>Weathercock stability</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/beta-rad</property>
          <value> 0.12 </value>
       </product>
    </function>
    <function name="aero/coefficient/Cnr">
       <description>Yaw damping</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>aero/bi2vel</property>
          <property>velocities/r-aero-rad_sec</property>
          <value> -1.0 </value>
       </product>
    </function>
    <function name="aero/coefficient/Cndr">
       <description>Yaw moment due to rudder</description>
       <product>
          <property>aero/qbar-psf</property>
          <property>metrics/Sw-sqft</property>
          <property>metrics/bw-ft</property>
          <property>fcs/rudder-pos-rad</property>
          <value> -0.08 </value>
       </product>
    </function>
  </axis>

 </aerodynamics>
</fdm_config>
