<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="damped_joint" instantiationToken="{5b0e3c2a-8d1f-4c6e-9a57-0d2f3e4b6a71}"
  description="A damped rotary joint, J dw/dt + b w = tau (ardoise's test FMU)" generationTool="ardoise tests/fmu"
  variableNamingConvention="flat">
  <CoSimulation modelIdentifier="damped_joint" canHandleVariableCommunicationStepSize="true"/>
  <DefaultExperiment startTime="0.0" stopTime="10.0" stepSize="0.01"/>
  <ModelVariables>
    <Float64 name="time" valueReference="1000" causality="independent" variability="continuous" description="[s]"/>
    <Float64 name="angle" valueReference="0" causality="output" variability="continuous" initial="exact" start="0.0" description="joint angle [rad]"/>
    <Float64 name="velocity" valueReference="1" causality="output" variability="continuous" initial="exact" start="0.0" description="joint velocity [rad/s]"/>
    <Float64 name="torque" valueReference="2" causality="input" variability="continuous" start="0.0" description="applied torque [N m]"/>
    <Float64 name="inertia" valueReference="3" causality="parameter" variability="fixed" start="1.0" description="J [kg m2]"/>
    <Float64 name="damping" valueReference="4" causality="parameter" variability="fixed" start="0.5" description="b [N m s/rad]"/>
    <Float64 name="fail_at" valueReference="5" causality="parameter" variability="fixed" start="-1.0" description="the doStep reaching this time fails [s]; negative: never"/>
    <Float64 name="crash_at" valueReference="6" causality="parameter" variability="fixed" start="-1.0" description="the doStep reaching this time crashes the process [s]; negative: never"/>
    <Int32 name="substeps" valueReference="7" causality="parameter" variability="fixed" start="1" description="exact integration steps per doStep"/>
  </ModelVariables>
  <ModelStructure>
    <Output valueReference="0"/>
    <Output valueReference="1"/>
  </ModelStructure>
</fmiModelDescription>
