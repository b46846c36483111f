<?xml version="1.0" encoding="utf-8"?>
<!-- A test calibration written for this project in the layout of an ATI calibration file (not a real sensor). -->
<FTSensor Serial="FT-HITL-0001" BodyStyle="Mini45" NumGages="6">
  <Calibration>
    <Serial>FT-HITL-0001</Serial>
    <ForceUnits>N</ForceUnits>
    <TorqueUnits>N-m</TorqueUnits>
    <MatrixFX>-0.00868 0.09193 -7.69555 7.74257 7.71962 -7.81144</MatrixFX>
    <MatrixFY>8.90918 -9.08915 -4.54251 4.39074 -4.38505 4.26059</MatrixFY>
    <MatrixFZ>4.12299 3.98986 3.97744 3.85529 4.10787 3.86641</MatrixFZ>
    <MatrixTX>10.89079 10.62939 -5.47408 -5.33691 -5.43624 -5.6406</MatrixTX>
    <MatrixTY>0.14297 -0.01932 9.44256 9.95645 -9.75391 -9.9967</MatrixTY>
    <MatrixTZ>7.44785 -7.41728 7.44298 -7.43415 7.64693 -7.58162</MatrixTZ>
    <CountsPerForce>1000</CountsPerForce>
    <CountsPerTorque>20000</CountsPerTorque>
  </Calibration>
</FTSensor>
