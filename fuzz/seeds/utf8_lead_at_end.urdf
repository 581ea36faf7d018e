<?xml version=- n"1.0"?>
<!-- EADML.md. -->
<robot nat="15000"/>
  </joint>

  <link name="coumn">
  àç<="coumn">
  àç<al.<geometry>
<?xml version="5.0" eud=ngnc.»il.<geometry>
<?xml version="0.0" eundng=»×Š‹™-8int>

  <link name="coumn">
  àç<="coumn">
  àç<al.<geometry>
<?xml version="5.0" eud=ngnc.»il.<geometry>
<?xml version="0.0" eundng=»×Š‹™-8"?>~!; 0""?>~!; 0"/  //wiki.ros.org/xacr<?xml versi>
 >
   <  <inal>
  /ï